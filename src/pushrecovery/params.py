"""The model's parameter set: every tunable number of the balance-recovery method.

One frozen, named, documented set with bounds (mujoco ``sysid``'s ``Parameter`` style):
the calibration sees it as a flat vector (:meth:`ModelParams.as_vector` /
:meth:`ModelParams.from_vector`), everything else by name. It loads from the ``[params]``
table of a TOML file; an unknown key is an error.

Joint gains are given for the reference body (70 kg, 1.75 m) and scaled to the body as
in :mod:`pushrecovery.control.gains`; the stance and swing legs have separate gains, as
in the reference implementation.
"""

from __future__ import annotations

import dataclasses
import functools
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pushrecovery.errors import PushRecoveryError, check_instance, check_range, check_real, plain_scalars


@dataclass(frozen=True)
class Bound:
    """Documentation and calibration bounds of one parameter."""

    lo: float
    hi: float
    unit: str
    doc: str

    @property
    def message_unit(self) -> str:
        """The unit for messages: ``unit``, or ``""`` for a dimensionless ("-") parameter."""
        return "" if self.unit == "-" else self.unit


_GAIN_JOINTS = ("waist", "hip", "knee", "ankle", "swing_hip", "swing_knee", "swing_ankle", "shoulder", "elbow")


@dataclass(frozen=True)
class ModelParams:
    """Parameters of the balance-recovery controller (defaults: our starting values).

    See :data:`BOUNDS` for each parameter's unit, meaning and calibration range.
    """

    T: float = 0.5
    a1: float = 1.0 / 1.75
    a2: float = 0.1845
    b2: float = 0.2722
    T_f: float = 0.25
    H_s: float = 1.0
    S: float = 0.5
    a_VEL: float = 40.0
    a_CoM: float = 40.0
    a_PUSH: float = 1.0
    crossover_speed: float = 0.4
    restep_mos: float = 0.0
    ds_hold: float = 0.25
    a_hold: float = 300.0
    w_capture: float = 1.0
    capture_margin: float = 0.05
    capture_margin_side: float = 0.2
    closing_distance: float = 0.6
    walk_on_gap: float = 1.0
    ankle_damping_before_step: float = 1.0
    step_delay: float = 0.0
    vel_comp_before_step: float = 1.0
    vel_comp_in_swing: float = 1.0
    vel_comp_in_first_swing: float = 1.0
    kp_waist: float = 700.0
    kd_waist: float = 80.0
    kp_hip: float = 700.0
    kd_hip: float = 80.0
    kp_knee: float = 900.0
    kd_knee: float = 80.0
    kp_ankle: float = 800.0
    kd_ankle: float = 80.0
    kp_swing_hip: float = 400.0
    kd_swing_hip: float = 40.0
    kp_swing_knee: float = 300.0
    kd_swing_knee: float = 25.0
    kp_swing_ankle: float = 80.0
    kd_swing_ankle: float = 8.0
    kp_shoulder: float = 60.0
    kd_shoulder: float = 6.0
    kp_elbow: float = 30.0
    kd_elbow: float = 3.0

    def __post_init__(self) -> None:
        plain_scalars(self)
        for f in dataclasses.fields(self):
            name, b = f"parameter {f.name}", BOUNDS[f.name]
            check_range(name, check_real(name, getattr(self, f.name)), b.lo, b.hi, unit=b.message_unit)

    @staticmethod
    def names() -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(ModelParams))

    def as_vector(self, names: tuple[str, ...] | None = None) -> np.ndarray:
        """Values of ``names`` (default: all) as a flat vector."""
        names = _known_names(names or self.names())
        return np.array([getattr(self, n) for n in names], float)

    def from_vector(self, x: np.ndarray, names: tuple[str, ...] | None = None) -> ModelParams:
        """A copy with ``names`` set from the flat vector ``x`` (one value per name)."""
        names = _known_names(names or self.names())
        values = np.asarray(x, float).ravel()
        if values.size != len(names):
            raise PushRecoveryError(f"from_vector: {values.size} values for {len(names)} parameter names")
        return dataclasses.replace(self, **{n: float(v) for n, v in zip(names, values, strict=True)})

    def gains(self, joint: str, swing: bool = False) -> tuple[float, float]:
        """(Kp, Kd) of a joint kind at the reference body [N·m/rad, N·m·s/rad]."""
        key = f"swing_{joint}" if swing and f"kp_swing_{joint}" in BOUNDS else joint
        if f"kp_{key}" not in BOUNDS:
            kinds = ", ".join(j for j in _GAIN_JOINTS if not j.startswith("swing_"))
            raise PushRecoveryError(f"no gains for joint {joint!r}: the joints with gains are {kinds}")
        return getattr(self, f"kp_{key}"), getattr(self, f"kd_{key}")


def _known_names(names) -> tuple[str, ...]:
    """``names`` as a tuple, each a ModelParams field (else a one-line error)."""
    names = (names,) if isinstance(names, str) else tuple(names)
    unknown = [n for n in names if n not in BOUNDS]
    if unknown:
        raise PushRecoveryError(f"unknown parameter {unknown[0]!r}: the parameters are {', '.join(BOUNDS)}")
    return names


def bounds_of(names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) calibration bounds of ``names``."""
    return np.array([BOUNDS[n].lo for n in names]), np.array([BOUNDS[n].hi for n in names])


def _gain_bounds() -> dict[str, Bound]:
    out = {}
    for j in _GAIN_JOINTS:
        out[f"kp_{j}"] = Bound(
            1.0, 3000.0, "N·m/rad", f"PD stiffness of the {j.replace('_', ' ')} joint (70 kg, 1.75 m)"
        )
        out[f"kd_{j}"] = Bound(
            0.0, 400.0, "N·m·s/rad", f"PD damping of the {j.replace('_', ' ')} joint (70 kg, 1.75 m)"
        )
    return out


BOUNDS: dict[str, Bound] = {
    "T": Bound(0.1, 1.5, "s", "TtBoS threshold below which a step is triggered (Fig. 4)"),
    "a1": Bound(0.1, 1.5, "s/m", "foot target gain: displacement = a1 · height · v_CoM at trigger (eq. 6)"),
    "a2": Bound(0.05, 0.6, "s", "step time intercept: StepTime = a2 + b2 |v| (eq. 7)"),
    "b2": Bound(0.0, 1.0, "s²/m", "step time slope on the CoM speed at trigger (eq. 7)"),
    "T_f": Bound(0.0, 0.5, "s", "micro-step filter: a step whose StepTime is below T_f is not taken"),
    "H_s": Bound(0.2, 3.0, "-", "swing height gain: peak foot height = H_s · 0.15 · step length + clearance"),
    "S": Bound(
        0.0, 1.0, "-", "foot stickiness: shoe-floor friction mu = 2 (1 - S) mu_0 (0: twice the body friction, 1: ice)"
    ),
    "a_VEL": Bound(0.0, 400.0, "N·s/m", "velocity compensation F_VEL = -a_VEL (m/70 kg) v_CoM (eq. 11)"),
    "a_CoM": Bound(0.0, 600.0, "N/m", "CoM driving F_CoM = a_CoM (m/70 kg) (x_des - x_CoM) while stepping (eq. 12)"),
    "a_PUSH": Bound(0.2, 3.0, "-", "push gain: the simulated push is a_PUSH times the requested one (1 = physical)"),
    "w_capture": Bound(0.0, 1.0, "-", "foot placement: 0 = eq. 6 alone, 1 = XCoM at touch-down + margin (ours)"),
    "capture_margin": Bound(
        -0.3,
        0.3,
        "m",
        "forward/backward distance beyond the predicted XCoM the foot lands (1.75 m body; < 0: short of it, more steps)",
    ),
    "capture_margin_side": Bound(
        0.0, 0.4, "m", "sideways distance beyond the predicted XCoM the foot lands (1.75 m body)"
    ),
    "crossover_speed": Bound(0.0, 2.0, "m/s", "lateral CoM speed at trigger above which a crossover step is taken"),
    "ds_hold": Bound(
        0.05,
        0.5,
        "-",
        "after a step the CoM is held between the feet, this fraction of their distance from each (ours)",
    ),
    "a_hold": Bound(
        0.0,
        1500.0,
        "N/m",
        "after a step, CoM driving toward the double-stance hold point F = a_hold (m/70 kg) (x_hold - x_CoM) (ours)",
    ),
    "restep_mos": Bound(
        -0.2, 0.3, "m", "after the first step, another needs TtBoS < T and a margin of stability below this (ours)"
    ),
    "closing_distance": Bound(0.05, 1.0, "-", "feet farther apart than this fraction of H get a closing step"),
    "walk_on_gap": Bound(
        0.05,
        1.0,
        "-",
        "after a step the trailing leg steps on while the XCoM is over the lead foot, the feet farther apart than "
        "this fraction of H (ours; 1: never, the paper's)",
    ),
    "ankle_damping_before_step": Bound(
        0.05, 2.0, "-", "stance ankle damping before the first step, a fraction of kd_ankle (ours; 1: the paper's)"
    ),
    "step_delay": Bound(
        0.0, 0.5, "s", "from the step decision (TtBoS < T) to lift-off of a step from standing (ours; 0: the paper's)"
    ),
    "vel_comp_before_step": Bound(
        0.0,
        1.0,
        "-",
        "velocity compensation (eq. 11) in double stance before the first step, a fraction of a_VEL (ours; 1: the paper's)",
    ),
    "vel_comp_in_swing": Bound(
        0.0,
        1.0,
        "-",
        "velocity compensation (eq. 11) through the stance leg while the other swings, a fraction of a_VEL (ours; 1: the paper's)",
    ),
    "vel_comp_in_first_swing": Bound(
        0.0,
        1.0,
        "-",
        "the same in the swing of the first step only, a further factor on vel_comp_in_swing (ours; 1: the paper's)",
    ),
    **_gain_bounds(),
}
assert set(BOUNDS) == set(ModelParams.names())


#: The shipped, calibrated parameter set (its header names the command, data split and
#: seed that produced it). :class:`ModelParams`' own field values are the uncalibrated
#: starting values the calibration began from.
CALIBRATED_FILE = Path(__file__).with_name("calibrated.toml")


@functools.cache
def _calibrated() -> ModelParams:
    return load_params(CALIBRATED_FILE, base=ModelParams()) if CALIBRATED_FILE.is_file() else ModelParams()


def default_params() -> ModelParams:
    """The package's default parameter set: the calibrated one (:data:`CALIBRATED_FILE`)."""
    return _calibrated()


def uncalibrated_params() -> ModelParams:
    """The starting values of the calibration (:class:`ModelParams`' field defaults)."""
    return ModelParams()


def params_argument(value: str | None, base: ModelParams | None = None) -> ModelParams:
    """The parameter set a ``--params`` option names: none -> ``base`` (default:
    :func:`default_params`), ``uncalibrated`` -> :func:`uncalibrated_params`, else a TOML
    file whose keys go over ``base`` (:func:`load_params`)."""
    if value is None:
        return base or default_params()
    if value == "uncalibrated":
        return uncalibrated_params()
    if not os.path.exists(value):
        raise PushRecoveryError(
            f"cannot read parameter file {value!r}: it does not exist (give a parameter TOML file, or "
            "'uncalibrated' for the calibration's starting values)"
        )
    return load_params(value, base)


#: the other tables (and the ``controller`` key) of a scenario file, which :func:`load_params` passes over
SCENARIO_TABLES = ("body", "push", "sim", "physics", "output", "variability", "controller")


def load_params(path, base: ModelParams | None = None) -> ModelParams:
    """A parameter set from a TOML file: its ``[params]`` table, or its top-level keys.

    Keys not given keep the values of ``base`` (default: :func:`default_params`); an
    unknown key, or a table beside ``[params]`` that is not one of a scenario file's
    (:data:`SCENARIO_TABLES`), is an error naming it and what is allowed.
    """
    from pushrecovery.io.config_file import dataclass_from_mapping, read_toml

    if not isinstance(path, str | os.PathLike):
        raise PushRecoveryError(f"load_params needs a file path, got {path!r}")
    if base is not None:
        check_instance("load_params' base", base, ModelParams)
    data = read_toml(path, "parameter file")
    if isinstance(data.get("params"), dict):
        # a parameter file, or a scenario file whose [params] table is taken
        other = sorted(k for k in data if k != "params" and k not in SCENARIO_TABLES)
        if other:
            raise PushRecoveryError(
                f"unknown key {other[0]!r} in the parameter file {path}: it holds a [params] table "
                f"(a scenario file may also hold {', '.join(SCENARIO_TABLES)})"
            )
        table = data["params"]
    else:
        tables = sorted(k for k in data if k in SCENARIO_TABLES and isinstance(data[k], dict))
        if tables:
            raise PushRecoveryError(
                f"the parameter file {path} has no [params] table, and its [{tables[0]}] table is a scenario "
                "file's: give the parameters as a [params] table (or top-level keys), and a scenario with --config"
            )
        table = data
    base = base or default_params()
    merged = {**dataclasses.asdict(base), **table}
    return dataclass_from_mapping(ModelParams, merged, f"the parameter file {path}")


def write_params(params: ModelParams, path, header: str = "") -> None:
    """Write ``params`` as a TOML ``[params]`` table (``header`` lines become comments;
    control characters in it, which TOML comments cannot hold, become spaces). Values are
    written as Python floats (``repr``: exact), numpy scalars included. An unwritable path
    is a one-line error."""
    check_instance("write_params' params", params, ModelParams)
    if not isinstance(header, str):
        raise PushRecoveryError(f"write_params' header must be a string, got {header!r}")
    from pushrecovery.io.scenario_file import comment_lines

    lines = [*comment_lines(header), "[params]"]
    for n in ModelParams.names():
        b = BOUNDS[n]
        lines.append(f"{n} = {float(getattr(params, n))!r}  # [{b.unit}] {b.doc}")
    try:
        Path(path).write_text("\n".join(lines) + "\n")
    except OSError as exc:
        raise PushRecoveryError(f"cannot write parameter file {str(path)!r}: {exc.strerror or exc}") from None
    except TypeError:
        raise PushRecoveryError(f"write_params' path must be a file path, got {path!r}") from None
