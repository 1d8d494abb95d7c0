"""Run options: how long, at which control rate, and how outcomes are judged."""

from __future__ import annotations

from dataclasses import dataclass

from pushrecovery.errors import PushRecoveryError, check_bool, check_range, check_real, plain_scalars


@dataclass(frozen=True)
class SimConfig:
    """Simulation loop options.

    Attributes:
        duration: simulated time [s] (the reference trials last 5 s).
        control_period: controller period [s]; an integer multiple of the physics step.
        settle: quiet standing before any push may start [s].
        fall_com_fraction: a fall is declared when the CoM drops below this fraction
            of its standing height [-] (or a body other than the feet touches the floor).
        rest_speed: horizontal CoM speed under which the body is at rest [m/s].
        after_fall: time simulated after a fall before the run stops [s].
        stop_after_rest: stop the run once, after the push, the body has stood at rest
            for this long [s]: horizontal CoM speed below ``rest_speed``, no step under
            way, a time to the support's boundary of at least 2 s where the controller
            reports one, and the CoM within 1 cm of where the rest began;
            ``None`` (default) runs the whole duration. Validation and calibration use
            1 s. Without the TtBoS condition an early stop hid one late fall among the
            818 trials (a body creeping toward the edge of its support at under 5 cm/s,
            which then stepped and fell); without the drift condition a body still
            creeping back over its feet ended up to 4 cm from where a full run ends.
        tick_means: record each tick's joint torques and ground reaction forces as their
            means over the tick's physics steps (default), or as the first step's values
            (``False``). The simulation is the same to the last bit either way; ``False``
            skips the per-step bookkeeping (about a tenth of a tick's time, BENCHMARKS.md
            "Session 20") where nothing reads those records: the calibration's model
            stage, whose cost reads steps, displacements and speeds only.
    """

    duration: float = 5.0
    control_period: float = 0.005
    settle: float = 0.5
    fall_com_fraction: float = 0.7
    rest_speed: float = 0.05
    after_fall: float = 1.0
    stop_after_rest: float | None = None
    tick_means: bool = True

    def __post_init__(self) -> None:
        plain_scalars(self)
        check_bool("sim tick_means", self.tick_means)
        for name in ("duration", "control_period", "settle", "fall_com_fraction", "rest_speed", "after_fall"):
            check_real(f"sim {name}", getattr(self, name))
        if self.stop_after_rest is not None:
            check_real("sim stop_after_rest", self.stop_after_rest)
        check_range("simulation duration", self.duration, 0.0, 600.0, unit="s", lo_open=True)
        check_range("control period", self.control_period, 1e-4, 0.1, unit="s")
        check_range("settle time", self.settle, 0.0, None, unit="s")
        check_range("fall CoM fraction", self.fall_com_fraction, 0.0, 1.0, lo_open=True)
        check_range("rest speed", self.rest_speed, 0.0, None, unit="m/s", lo_open=True)
        check_range("after-fall time", self.after_fall, 0.0, None, unit="s")
        if self.stop_after_rest is not None:
            check_range("stop-after-rest time", self.stop_after_rest, 0.0, None, unit="s", lo_open=True)


def substeps(control_period: float, timestep: float) -> int:
    """Physics steps per control tick; raise unless the ratio is an integer."""
    n = round(control_period / timestep)
    if n < 1 or abs(n * timestep - control_period) > 1e-9 * max(control_period, 1.0):
        raise PushRecoveryError(
            f"control period {control_period:g} s must be an integer multiple of the physics timestep {timestep:g} s"
        )
    return n
