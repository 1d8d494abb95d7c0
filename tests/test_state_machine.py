"""Locomotion state machine (Fig. 4) on synthetic state sequences."""

from __future__ import annotations

from pushrecovery.control.base import FALLEN, STANDING, STEP_LEFT, STEP_RIGHT
from pushrecovery.stepping.state_machine import LocomotionStateMachine


def test_stays_standing_while_balanced():
    sm = LocomotionStateMachine(0.5)
    for ttb in (3.0, 1.2, 0.51, 0.5, float("inf")):  # at T exactly: not below it
        tr = sm.update(ttb, step_done=False, fallen=False, preferred_side="r")
        assert not tr.start and sm.state == STANDING


def test_step_then_balanced_returns_to_standing():
    sm = LocomotionStateMachine(0.5)
    tr = sm.update(0.4, False, False, "l")
    assert tr.start and tr.side == "l" and sm.state == STEP_LEFT
    # mid-step: unbalanced but not done, stays stepping
    assert not sm.update(0.1, False, False, "r").start and sm.state == STEP_LEFT
    tr = sm.update(0.9, True, False, "r")
    assert tr.stop and sm.state == STANDING


def test_re_step_switches_leg():
    sm = LocomotionStateMachine(0.5)
    sm.update(0.2, False, False, "r")
    assert sm.state == STEP_RIGHT
    tr = sm.update(0.3, True, False, "r")  # landed, still unbalanced: the other leg steps
    assert tr.start and tr.side == "l" and sm.state == STEP_LEFT
    tr = sm.update(-0.1, True, False, "r")  # landed again, CoM outside: right again
    assert tr.start and tr.side == "r" and sm.state == STEP_RIGHT
    assert sm.update(2.0, True, False, "r").stop and sm.state == STANDING


def test_fall_is_absorbing():
    sm = LocomotionStateMachine(0.5)
    sm.update(0.2, False, False, "r")
    assert sm.update(0.2, False, True, "r").stop and sm.state == FALLEN
    assert not sm.update(5.0, True, False, "r").start and sm.state == FALLEN


def test_a_fall_while_standing_is_absorbing_too():
    sm = LocomotionStateMachine(0.5)
    tr = sm.update(2.0, False, True, "r")
    assert tr.stop and not tr.start and sm.state == FALLEN and sm.swing is None
    assert not sm.update(0.1, False, False, "r").start and sm.state == FALLEN  # no step after it


def test_cancelled_micro_step_goes_back_to_standing():
    sm = LocomotionStateMachine(0.5)
    sm.update(0.2, False, False, "r")
    sm.cancel()
    assert sm.state == STANDING and sm.swing is None


def test_re_step_needs_the_xcom_beyond_the_support():
    """With ``restep_mos``, a landing below the TtBoS threshold re-steps only while the
    margin of stability is below it (the XCoM beyond the support)."""
    sm = LocomotionStateMachine(0.5, restep_mos=0.0)
    sm.update(0.2, False, False, "r")
    tr = sm.update(0.3, True, False, "r", mos=0.04)  # TtBoS short, XCoM inside: stand
    assert tr.stop and sm.state == STANDING
    sm.update(0.2, False, False, "l")
    tr = sm.update(0.3, True, False, "r", mos=-0.02)  # XCoM outside: the other leg steps
    assert tr.start and tr.side == "r" and sm.state == STEP_RIGHT
    # without restep_mos (the paper's rule) TtBoS alone decides
    sm = LocomotionStateMachine(0.5)
    sm.update(0.2, False, False, "r")
    assert sm.update(0.3, True, False, "r", mos=0.04).start


def test_after_the_first_step_a_step_from_standing_needs_the_xcom_beyond_the_support():
    """The re-step gate holds from standing too, but not for the first step; a step
    cancelled by the micro-step filter does not count as the first."""
    sm = LocomotionStateMachine(0.5, restep_mos=0.0)
    assert not sm.stepped
    tr = sm.update(0.3, False, False, "r", mos=0.05)  # first step: TtBoS alone decides
    assert tr.start and sm.stepped
    sm.cancel()  # filtered out: not a step
    assert not sm.stepped and sm.state == STANDING
    assert sm.update(0.3, False, False, "l", mos=0.05).start
    sm.update(0.9, True, False, "l", mos=0.05)  # landed, balanced: stand
    assert sm.state == STANDING and sm.stepped
    assert not sm.update(0.3, False, False, "r", mos=0.05).start  # XCoM inside the support
    assert sm.update(0.3, False, False, "r", mos=-0.01).start  # beyond it
    sm.reset()
    assert not sm.stepped


def test_a_foot_moved_without_a_step_counts_as_the_first_step():
    """A foot the push has dragged to a new place (``relocated``) leaves the body as
    after a step: the re-step gate holds from then on, and a micro-step cancelled after
    a relocation does not undo it."""
    sm = LocomotionStateMachine(0.5, restep_mos=0.0)
    assert sm.relocated()  # it counts ...
    assert sm.stepped and sm.state == STANDING
    assert not sm.relocated()  # ... once
    assert not sm.update(0.3, False, False, "r", mos=0.05).start  # XCoM inside: no step
    assert sm.update(0.3, False, False, "r", mos=-0.01).start
    sm.cancel()
    assert sm.stepped and sm.state == STANDING
    sm.reset()
    assert not sm.stepped
