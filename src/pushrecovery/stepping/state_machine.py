"""Locomotion state machine (paper Fig. 4): standing, stepping right, stepping left.

It decides; it never touches the simulation. Inputs each tick are the balance measures
and the step progress; outputs are the state and, on a transition, which leg swings.

    S0 standing --TtBoS < T--> S1 / S2 (the leg chosen from where the CoM is heading)
    S1 / S2 --step done, TtBoS < T--> the other leg steps (S2 / S1)
    S1 / S2 --step done, balanced--> S0
    any --fall--> FALLEN (absorbing)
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
        restep_mos: at the end of a step, the other leg steps only if the margin of
            stability is also below this [m] (+inf: TtBoS alone decides, as in the paper).
    """

    def __init__(self, threshold: float, restep_mos: float = float("inf")):
        self.threshold = threshold
        self.restep_mos = restep_mos
        self.state = STANDING
        self.swing: str | None = None

    def reset(self) -> None:
        self.state, self.swing = STANDING, None

    def unbalanced(self, ttbos: float) -> bool:
        """TtBoS below the threshold (negative when the CoM is already outside)."""
        return ttbos < self.threshold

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
            if self.unbalanced(ttbos):
                self.swing = preferred_side
                self.state = swing_state(preferred_side)
                return Transition(start=True, side=preferred_side)
            return Transition()
        if not step_done:
            return Transition()
        if self.unbalanced(ttbos) and mos < self.restep_mos:
            self.swing = other(self.swing)
            self.state = swing_state(self.swing)
            return Transition(start=True, side=self.swing)
        self.state, self.swing = STANDING, None
        return Transition(stop=True)

    def cancel(self) -> None:
        """Abandon a step that was filtered out (micro-step): back to standing."""
        if self.state in (STEP_RIGHT, STEP_LEFT):
            self.state, self.swing = STANDING, None
