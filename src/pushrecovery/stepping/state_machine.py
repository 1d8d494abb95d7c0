"""Locomotion state machine (paper Fig. 4): standing, stepping right, stepping left.

It decides; it never touches the simulation. Inputs each tick are the balance measures
and the step progress; outputs are the state and, on a transition, which leg swings.

    S0 standing --TtBoS < T--> S1 / S2 (the leg chosen from where the CoM is heading)
    S1 / S2 --step done, TtBoS < T--> the other leg steps (S2 / S1)
    S1 / S2 --step done, balanced--> S0
    any --fall--> FALLEN (absorbing)

Beyond the paper, with ``restep_mos`` finite: every step after the first (a re-step at
touch-down, or a new step from standing) also needs MoS < restep_mos, the XCoM beyond
the support (Hof's condition at restep_mos = 0). With T near 1 s TtBoS alone keeps a
moving body stepping: it is always less than 1 s from the edge of its support, even when
its ankles and hips will stop it.
"""

from __future__ import annotations

from dataclasses import dataclass

from pushrecovery.control.base import FALLEN, STANDING, STEP_LEFT, STEP_RIGHT


def swing_state(side: str) -> int:
    """State of stepping with ``side`` ('r' -> S1, 'l' -> S2)."""
    return STEP_RIGHT if side == "r" else STEP_LEFT


def other(side: str) -> str:
    return "l" if side == "r" else "r"


@dataclass
class Transition:
    """A decision: ``start`` a step with ``side``, or ``stop`` stepping."""

    start: bool = False
    stop: bool = False
    side: str | None = None


class LocomotionStateMachine:
    """States S0 / S1 / S2 / FALLEN with the paper's transitions.

    Args:
        threshold: TtBoS threshold T [s].
        restep_mos: every step after the first (at the end of a step, or from standing)
            also needs the margin of stability below this [m] (+inf: TtBoS alone decides,
            as in the paper).

    Attributes:
        stepped: a step has been started since :meth:`reset` (and not cancelled), or a
            foot has moved without one (:meth:`relocated`).
    """

    def __init__(self, threshold: float, restep_mos: float = float("inf")):
        self.threshold = threshold
        self.restep_mos = restep_mos
        self.state = STANDING
        self.swing: str | None = None
        self.stepped = False
        self._stepped_before = False

    def reset(self) -> None:
        self.state, self.swing = STANDING, None
        self.stepped = self._stepped_before = False

    def unbalanced(self, ttbos: float) -> bool:
        """TtBoS below the threshold (negative when the CoM is already outside)."""
        return ttbos < self.threshold

    def wants_step(self, ttbos: float, mos: float = -float("inf")) -> bool:
        """Would a step start (from standing) or follow (at touch-down) now?

        TtBoS below T; after the first step, also MoS below ``restep_mos``.
        """
        return self.unbalanced(ttbos) and not self.gate_holds(mos)

    def gate_holds(self, mos: float) -> bool:
        """The re-step gate holds a step back: a step was taken and MoS is not below
        ``restep_mos`` (the XCoM is inside the support)."""
        return self.stepped and not mos < self.restep_mos

    def begin(self, side: str) -> None:
        """Enter the swing state of ``side`` (a step the controller starts itself, such
        as the closing step)."""
        self._stepped_before = self.stepped
        self.state, self.swing, self.stepped = swing_state(side), side, True

    def update(
        self, ttbos: float, step_done: bool, fallen: bool, preferred_side: str, mos: float = -float("inf")
    ) -> Transition:
        """Advance one tick.

        Args:
            ttbos: time to BoS boundary [s].
            step_done: the current swing foot has landed (ignored while standing).
            fallen: a fall was detected.
            preferred_side: leg to use if a step starts from standing.
            mos: margin of stability [m] (used for the re-step, see ``restep_mos``).
        """
        if self.state == FALLEN:
            return Transition()
        if fallen:
            self.state, self.swing = FALLEN, None
            return Transition(stop=True)
        if self.state == STANDING:
            if self.wants_step(ttbos, mos):
                self.begin(preferred_side)
                return Transition(start=True, side=preferred_side)
            return Transition()
        if not step_done:
            return Transition()
        if self.wants_step(ttbos, mos):
            self.begin(other(self.swing))
            return Transition(start=True, side=self.swing)
        self.state, self.swing = STANDING, None
        return Transition(stop=True)

    def relocated(self) -> bool:
        """A foot has moved to a new place without a step (dragged by the push): the body
        stands where no step put it, and is treated as after one from now on (``stepped``:
        the re-step gate applies, and the controller's after-step rules). Only while
        standing before any step; returns whether it counted (during a swing, or after a
        step, ``stepped`` is already set)."""
        if self.state != STANDING or self.stepped:
            return False
        self.stepped = True
        return True

    def cancel(self) -> None:
        """Abandon a step that was filtered out (micro-step): back to standing, and
        ``stepped`` as it was before the step began."""
        if self.state in (STEP_RIGHT, STEP_LEFT):
            self.state, self.swing = STANDING, None
            self.stepped = self._stepped_before
