"""Maximum voluntary joint torques of Anderson, Madigan & Nussbaum (2007) and the check
that simulated leg torques stay under them (paper §7.2, Fig. 10).

Active torque limit of one exertion (e.g. knee extension)::

    T(θ, ω) = C1 · m · g · h · cos(C2 (θ − C3)) · f(ω)                      [N·m]

    f(ω) = (2 C4 C5 + ω (C5 − 3 C4)) / (2 C4 C5 + ω (2 C5 − 4 C4))               ω ≥ 0
    f(ω) = (2 C4 C5 − ω (C5 − 3 C4)) / (2 C4 C5 − ω (2 C5 − 4 C4)) · (1 − C6 ω)  ω < 0

m body mass [kg], g = 9.81 m/s², h body height [m], θ [rad], ω [rad/s]; C1 [-] is the peak
isometric torque over m·g·h, C2 [-] the width of the torque-angle cosine
(C2 = π / (θ_max − θ_min)), C3 [rad] the angle of peak torque, C4 and C5 [rad/s] the
concentric speeds at which f = 0.75 and f = 0.5 (f(C4) = 3/4 and f(C5) = 1/2 follow from
the formula), C6 [s/rad] the change of slope from concentric to eccentric. T is clamped at
0 where the cosine or f is negative (a muscle cannot push). Coefficients: young men
(18-25 y), means of Anderson et al. Table 3, as carried in RBDL's muscle addon
(``Millard2016TorqueMuscle.cc``, ``Anderson2007Table3Mean``); see
``shared/REFERENCE-FACTS.md``.

Anderson's conventions, and how they were established
-----------------------------------------------------
The reference material gives only the formula and the table; the conventions below are
what the coefficients and RBDL's use of them pin down.

* Angles are anatomical, one angle per joint shared by both exertion directions
  (RBDL's ``Millard2016TorqueMuscle`` takes one angle sign and offset per joint for both
  of its torque directions):

  - hip: flexion positive, 0 = neutral (thigh in line with the trunk);
  - knee: flexion positive, 0 = full extension;
  - ankle: dorsiflexion positive, 0 = neutral (foot at 90° to the shank).

  The angles of peak torque C3 confirm this, each muscle group being strongest when
  stretched: hip extensors at 53° hip flexion (C3 = 0.932), hip flexors at 12° hip
  extension (−0.214), knee extensors at 65° knee flexion (1.133), knee flexors at 30°
  (0.522), plantarflexors at 23° dorsiflexion (0.408), dorsiflexors at 11° plantarflexion
  (−0.187). Had the ankle been measured from 0 = foot in line with the shank, C3 would be
  near ±π/2 instead. RBDL's sample model ``addons/luamodel/samplemodelwithtorquemuscles.lua``
  (sagittal hinges about +y with x forward and z up, so +q is hip extension, knee
  flexion and plantarflexion) gives its hip, knee and ankle angle signs −1, +1, −1:
  flexion, flexion and dorsiflexion positive again.
* Velocity: ω > 0 is a concentric contraction of the exertion in question (the joint
  moves in the direction of the torque), ω < 0 eccentric. f falls from 1 with ω > 0
  (to 3/4 at C4, 1/2 at C5), which only makes sense for shortening; RBDL takes the
  fibre velocity with the sign of the joint torque for the same reason. So ω is not the
  derivative of θ: for an extension torque ω = −dθ/dt.

Mapping from this model (``body/joints.py``)
--------------------------------------------
The model's ``hip_*_flex`` (thigh forward), ``knee_*_flex`` (flexion, 0 = straight) and
``ankle_*_flex`` (dorsiflexion) are all 0 in upright standing with the foot flat, i.e.
at Anderson's zeros and with his signs, so θ = q for every torque (:data:`MAPPINGS`:
sign +1, offset 0). Torques are positive in the +q direction, so a negative model torque
is hip extension, knee extension or plantarflexion (as in ``joints.py``, whose torque
ranges are (−C1_extension, +C1_flexion)), and a positive one hip flexion, knee flexion
or dorsiflexion. The exertion's ω is ``direction · dq/dt`` where direction is the sign
of the model torque it produces:

=====================  ============  ===========  ===========  ===============
torque                 model DoF     model τ      θ            ω
=====================  ============  ===========  ===========  ===============
hip_extension          hip_*_flex    τ < 0        q            −dq/dt
hip_flexion            hip_*_flex    τ > 0        q            +dq/dt
knee_extension         knee_*_flex   τ < 0        q            −dq/dt
knee_flexion           knee_*_flex   τ > 0        q            +dq/dt
ankle_plantarflexion   ankle_*_flex  τ < 0        q            −dq/dt
ankle_dorsiflexion     ankle_*_flex  τ > 0        q            +dq/dt
=====================  ============  ===========  ===========  ===============

Example: the knee flexed 90° (q = π/2) is θ = π/2 for both knee surfaces; a knee that
extends (dq/dt < 0) under an extension torque is concentric (ω > 0), one that keeps
flexing under it, as at a step's touchdown, is eccentric (ω < 0).

Caveats
-------
* With these mean coefficients the eccentric branch does not exceed isometric for every
  exertion: f(ω < 0) > 1 near ω = 0 only where C6 > (C5 − C4) / (2 C4 C5), i.e. hip
  extension and flexion, knee flexion and dorsiflexion. Those four rise to a maximum
  (1.04 hip extension at ω ≈ −1.1 rad/s, 1.09 hip flexion at −1.9, 1.30 knee flexion at
  −5.1, 1.31 dorsiflexion at −2.6) and then fall, reaching 0 at ω = −ω_max, the speed
  where the concentric f reaches 0 (Anderson's parameterisation, not physiology; RBDL
  notes the same). For knee extension f < 1 for all ω < 0 (it falls from ω = 0 and
  reaches 0 at ω = −20 rad/s). For plantarflexion f dips to 0.97 (ω ≈ −1.1 rad/s), is
  above 1 only beyond ω ≈ −2.8 rad/s and then grows without bound. These are the
  published curves, used as they are; T is meant for the moderate speeds of the
  dynamometer tests.
* The concentric f of plantarflexion never reaches 0 (C5 > 3 C4): it tends to
  (C5 − 3 C4) / (2 C5 − 4 C4) ≈ 0.19.
* Anderson measured single joints on a dynamometer; two-joint muscles make the real
  limits depend on the neighbouring joints' angles, which T ignores.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pushrecovery.errors import PushRecoveryError, check_choice, check_range, check_real, short_repr
from pushrecovery.io.run_folder import save_figure

G = 9.81  # [m/s²], the value Anderson et al. normalised by


@dataclass(frozen=True)
class AndersonRow:
    """One exertion of Anderson et al. (2007) Table 3 (young men, means).

    Attributes:
        name: exertion, e.g. ``"knee_extension"``.
        joint: ``"hip"``, ``"knee"`` or ``"ankle"``.
        direction: sign of the model torque this exertion produces (−1 extension /
            plantarflexion, +1 flexion / dorsiflexion) [-].
        c1: peak isometric torque over m·g·h [-].
        c2: width of the torque-angle cosine [-].
        c3: angle of peak torque [rad].
        c4: concentric speed at 75 % of isometric torque [rad/s].
        c5: concentric speed at 50 % of isometric torque [rad/s].
        c6: concentric-to-eccentric slope change [s/rad].
    """

    name: str
    joint: str
    direction: int
    c1: float
    c2: float
    c3: float
    c4: float
    c5: float
    c6: float


TABLE: tuple[AndersonRow, ...] = (
    AndersonRow("hip_extension", "hip", -1, 0.161, 0.958, 0.932, 1.578, 3.190, 0.242),
    AndersonRow("hip_flexion", "hip", +1, 0.113, 0.738, -0.214, 2.095, 4.267, 0.218),
    AndersonRow("knee_extension", "knee", -1, 0.163, 1.258, 1.133, 1.517, 3.952, 0.095),
    AndersonRow("knee_flexion", "knee", +1, 0.087, 0.869, 0.522, 2.008, 5.233, 0.304),
    AndersonRow("ankle_plantarflexion", "ankle", -1, 0.095, 1.391, 0.408, 0.987, 3.558, 0.295),
    AndersonRow("ankle_dorsiflexion", "ankle", +1, 0.033, 1.510, -0.187, 0.699, 1.940, 0.828),
)
ROWS: dict[str, AndersonRow] = {r.name: r for r in TABLE}
TORQUE_NAMES: tuple[str, ...] = tuple(ROWS)


@dataclass(frozen=True)
class AngleMapping:
    """How one model hinge maps to Anderson's joint angle: θ = sign · (q − offset).

    Attributes:
        joint: ``"hip"``, ``"knee"`` or ``"ankle"``.
        dof: model hinge suffix; the DoF is ``f"{joint}_{side}_{dof}"``.
        sign: +1 where the model's +q is Anderson's +θ [-].
        offset: model angle at Anderson's θ = 0 [rad].
        negative: exertion used when the model torque is < 0.
        positive: exertion used when the model torque is >= 0.
    """

    joint: str
    dof: str
    sign: float
    offset: float
    negative: str
    positive: str


MAPPINGS: dict[str, AngleMapping] = {
    "hip": AngleMapping("hip", "flex", +1.0, 0.0, "hip_extension", "hip_flexion"),
    "knee": AngleMapping("knee", "flex", +1.0, 0.0, "knee_extension", "knee_flexion"),
    "ankle": AngleMapping("ankle", "flex", +1.0, 0.0, "ankle_plantarflexion", "ankle_dorsiflexion"),
}
JOINT_KINDS: tuple[str, ...] = tuple(MAPPINGS)


def _row(torque_name: str) -> AndersonRow:
    check_choice("torque", torque_name, TORQUE_NAMES)
    return ROWS[torque_name]


def _mapping(joint_kind: str) -> AngleMapping:
    check_choice("joint kind", joint_kind, JOINT_KINDS)
    return MAPPINGS[joint_kind]


def _body(mass: float, height: float) -> float:
    """m·g·h [N·m]."""
    m = check_range("mass", check_real("mass", mass), 0.0, unit="kg", lo_open=True)
    h = check_range("height", check_real("height", height), 0.0, unit="m", lo_open=True)
    return m * G * h


def _finite_array(name: str, value) -> np.ndarray:
    """``value`` as a float array whose entries are all finite, else the one-line error."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise PushRecoveryError(f"{name} must be numbers [rad or rad/s], got {short_repr(value)}") from None
    if not np.isfinite(a).all():
        raise PushRecoveryError(f"{name} must be finite numbers (a NaN or an infinity was given)")
    return a


def velocity_factor(torque_name: str, omega) -> np.ndarray:
    """Anderson's torque-velocity factor f(ω) [-] (module docstring), unclamped.

    ``omega``: Anderson's ω [rad/s], > 0 concentric; any shape.
    """
    r = _row(torque_name)
    w = _finite_array("angular velocity", omega)
    a = 2.0 * r.c4 * r.c5
    b = r.c5 - 3.0 * r.c4
    c = 2.0 * r.c5 - 4.0 * r.c4
    # Both denominators are positive for every row of TABLE (c > 0), so no branch divides by 0.
    concentric = (a + w * b) / (a + w * c)
    eccentric = (a - w * b) / (a - w * c) * (1.0 - r.c6 * w)
    return np.where(w >= 0.0, concentric, eccentric)


def anderson_limit(torque_name: str, theta, omega, mass: float, height: float) -> np.ndarray:
    """Maximum active torque T(θ, ω) [N·m], >= 0, of one exertion.

    Args:
        torque_name: one of :data:`TORQUE_NAMES`.
        theta: Anderson's joint angle [rad] (module docstring), array-like.
        omega: Anderson's angular velocity [rad/s], > 0 concentric; broadcasts with theta.
        mass: body mass m [kg].
        height: body height h [m].

    Returns:
        T, broadcast shape of theta and omega; 0 where cos(C2 (θ − C3)) < 0 or f(ω) < 0.
    """
    r = _row(torque_name)
    mgh = _body(mass, height)
    th = _finite_array("joint angle", theta)
    w = _finite_array("angular velocity", omega)
    try:
        np.broadcast_shapes(th.shape, w.shape)
    except ValueError:
        raise PushRecoveryError(f"joint angle {th.shape} and angular velocity {w.shape} do not broadcast") from None
    angle = np.cos(r.c2 * (th - r.c3))
    t = r.c1 * mgh * angle * velocity_factor(torque_name, w)
    return np.where((angle < 0.0) | (t < 0.0), 0.0, t)


def anderson_coordinates(torque_name: str, model_angle, model_velocity) -> tuple[np.ndarray, np.ndarray]:
    """(θ, ω) of one exertion from the model's hinge angle q [rad] and dq/dt [rad/s].

    θ = sign · (q − offset) (:data:`MAPPINGS`); ω = direction · dq/dt, > 0 when the joint
    moves the way the exertion pushes it (concentric).
    """
    r = _row(torque_name)
    mp = MAPPINGS[r.joint]
    theta = mp.sign * (np.asarray(model_angle, dtype=float) - mp.offset)
    omega = r.direction * np.asarray(model_velocity, dtype=float)
    return theta, omega


def torque_limit(joint_kind: str, model_angle, model_velocity, model_torque, mass: float, height: float) -> np.ndarray:
    """Limit [N·m] on |model_torque| from the surface its sign selects.

    τ < 0 uses the extension (plantarflexion) exertion, τ >= 0 the flexion (dorsiflexion)
    one; τ = 0 is within either. Inputs broadcast together.
    """
    mp = _mapping(joint_kind)
    q, qd, tau = np.broadcast_arrays(
        np.asarray(model_angle, dtype=float),
        np.asarray(model_velocity, dtype=float),
        np.asarray(model_torque, dtype=float),
    )
    out = np.empty(q.shape)
    for name, mask in ((mp.negative, tau < 0.0), (mp.positive, tau >= 0.0)):
        theta, omega = anderson_coordinates(name, q[mask], qd[mask])
        out[mask] = _limit_or_nan(name, theta, omega, mass, height)
    return out


def _limit_or_nan(name: str, theta: np.ndarray, omega: np.ndarray, mass: float, height: float) -> np.ndarray:
    """:func:`anderson_limit` of the finite samples of a recording, NaN (never within the
    limit) where a sample is not finite (a run that diverged)."""
    ok = np.isfinite(theta) & np.isfinite(omega)
    lim = np.full(theta.shape, np.nan)
    lim[ok] = anderson_limit(name, theta[ok], omega[ok], mass, height)
    return lim


def within_limits(joint_kind: str, model_angle, model_velocity, model_torque, mass: float, height: float) -> np.ndarray:
    """Boolean array: |τ| <= T(θ, ω) of the exertion selected by the sign of τ.

    Args:
        joint_kind: ``"hip"``, ``"knee"`` or ``"ankle"`` (their ``*_flex`` hinges).
        model_angle: q [rad], model convention (``body/joints.py``).
        model_velocity: dq/dt [rad/s].
        model_torque: applied torque [N·m], positive in the +q direction.
        mass: body mass [kg].
        height: body height [m].
    """
    limit = torque_limit(joint_kind, model_angle, model_velocity, model_torque, mass, height)
    return np.abs(np.asarray(model_torque, dtype=float)) <= limit


def fraction_within(joint_kind: str, model_angle, model_velocity, model_torque, mass: float, height: float) -> float:
    """Fraction [-] of samples with |τ| <= T; NaN when there are no samples."""
    ok = within_limits(joint_kind, model_angle, model_velocity, model_torque, mass, height)
    return float(np.mean(ok)) if ok.size else math.nan


@dataclass(frozen=True)
class LimitCheck:
    """Result for one leg hinge and one exertion over a recording.

    Attributes:
        dof: model hinge, e.g. ``"knee_r_flex"``.
        torque: exertion, e.g. ``"knee_extension"``.
        n: samples whose torque sign selects this exertion [-].
        fraction_within: share of those with |τ| <= T [-] (NaN when n = 0).
        worst_ratio: max |τ| / T [-] (inf where T = 0 with τ != 0; NaN when n = 0).
    """

    dof: str
    torque: str
    n: int
    fraction_within: float
    worst_ratio: float


def check_recording(
    time, angle, torque, mass: float, height: float, dof_names, velocity=None
) -> tuple[LimitCheck, ...]:
    """Check the hip, knee and ankle flexion hinges of a recording against T(θ, ω).

    Args:
        time: (n,) [s].
        angle: (n, ndof) hinge angles [rad], columns named by ``dof_names``.
        torque: (n, ndof) applied torques [N·m].
        mass: body mass [kg].
        height: body height [m].
        dof_names: column names (``body.joints.DOF_NAMES`` for a ``Recording``).
        velocity: (n, ndof) dq/dt [rad/s]; default: ``np.gradient`` of ``angle``.

    Returns:
        One :class:`LimitCheck` per ``{hip,knee,ankle}_{side}_flex`` column and exertion.
    """
    t = np.asarray(time, dtype=float)
    q = np.asarray(angle, dtype=float)
    tau = np.asarray(torque, dtype=float)
    if isinstance(dof_names, str) or not hasattr(dof_names, "__iter__"):
        raise PushRecoveryError(f"dof_names must be the columns' names, got {short_repr(dof_names)}")
    names = list(dof_names)
    if q.shape != tau.shape or q.ndim != 2 or q.shape[0] != t.shape[0] or q.shape[1] != len(names):
        raise PushRecoveryError(
            f"angle {q.shape} and torque {tau.shape} must both be (len(time), len(dof_names)) = "
            f"({t.shape[0]}, {len(names)})"
        )
    if not np.isfinite(t).all():
        raise PushRecoveryError("time must be finite numbers [s] (a NaN or an infinity was given)")
    if t.ndim != 1 or (t.shape[0] > 1 and not (np.diff(t) > 0).all()):
        raise PushRecoveryError("time must be an (n,) array of strictly increasing times [s]")
    if velocity is None:
        if t.shape[0] < 2:
            raise PushRecoveryError(f"need at least 2 samples to differentiate angles, got {t.shape[0]}")
        qd = np.gradient(q, t, axis=0)
    else:
        qd = np.asarray(velocity, dtype=float)
        if qd.shape != q.shape:
            raise PushRecoveryError(f"velocity {qd.shape} must match angle {q.shape}")
    out: list[LimitCheck] = []
    for j, name in enumerate(names):
        parts = name.split("_")
        if len(parts) != 3 or parts[0] not in MAPPINGS or parts[2] != MAPPINGS[parts[0]].dof:
            continue
        mp = MAPPINGS[parts[0]]
        for ex, mask in ((mp.negative, tau[:, j] < 0.0), (mp.positive, tau[:, j] >= 0.0)):
            theta, omega = anderson_coordinates(ex, q[mask, j], qd[mask, j])
            lim = _limit_or_nan(ex, theta, omega, mass, height)
            mag = np.abs(tau[mask, j])
            n = int(mask.sum())
            if n == 0:
                out.append(LimitCheck(name, ex, 0, math.nan, math.nan))
                continue
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(mag == 0.0, 0.0, mag / lim)
            out.append(LimitCheck(name, ex, n, float(np.mean(mag <= lim)), float(np.max(ratio))))
    return tuple(out)


def plot_torque_surface(
    torque_name: str,
    mass: float,
    height: float,
    png,
    *,
    theta=None,
    omega=None,
    torque=None,
    theta_range: tuple[float, float] | None = None,
    omega_range: tuple[float, float] | None = None,
    title: str | None = None,
) -> Path:
    """Heat map of T(θ, ω) with simulated samples on top (the paper's Fig. 10), as PNG.

    Args:
        torque_name: one of :data:`TORQUE_NAMES`.
        mass, height: body mass [kg] and height [m].
        png: output path.
        theta, omega: samples in Anderson's coordinates [rad], [rad/s]
            (:func:`anderson_coordinates`), or None.
        torque: |τ| of the samples [N·m]; when given, samples under T are white, over red
            (the legend gives how far over: the largest |τ| / T where T > 0, and how many
            are over a T of 0).
        theta_range, omega_range: axes; default: the cosine's positive lobe and ±1.5 C5,
            widened to hold the samples.

    Returns:
        The PNG path.
    """
    from matplotlib.figure import Figure  # Figure.savefig renders with Agg, no pyplot state

    r = _row(torque_name)
    half = math.pi / (2.0 * r.c2)
    th_lo, th_hi = theta_range if theta_range is not None else (r.c3 - half, r.c3 + half)
    w_lo, w_hi = omega_range if omega_range is not None else (-1.5 * r.c5, 1.5 * r.c5)
    th_s = None if theta is None else np.ravel(np.asarray(theta, dtype=float))
    w_s = None if omega is None else np.ravel(np.asarray(omega, dtype=float))
    if (th_s is None) != (w_s is None) or (th_s is not None and th_s.shape != w_s.shape):
        raise PushRecoveryError("theta and omega samples must be given together, with the same number of values")
    if th_s is not None and th_s.size:
        if theta_range is None:
            th_lo, th_hi = min(th_lo, th_s.min()), max(th_hi, th_s.max())
        if omega_range is None:
            w_lo, w_hi = min(w_lo, w_s.min()), max(w_hi, w_s.max())
    tg, wg = np.meshgrid(np.linspace(th_lo, th_hi, 161), np.linspace(w_lo, w_hi, 161), indexing="ij")
    surface = anderson_limit(torque_name, tg, wg, mass, height)  # (161, 161)

    fig = Figure(figsize=(6.4, 4.8), constrained_layout=True)
    ax = fig.subplots()
    mesh = ax.pcolormesh(wg, tg, surface, shading="auto", cmap="viridis")
    ax.contour(wg, tg, surface, levels=8, colors="w", linewidths=0.5, alpha=0.6)
    fig.colorbar(mesh, ax=ax, label="max. voluntary torque T [N·m]")
    if th_s is not None and th_s.size:
        if torque is None:
            ax.scatter(w_s, th_s, s=6, c="k", label="samples")
        else:
            mag = np.abs(np.ravel(np.asarray(torque, dtype=float)))
            if mag.shape != th_s.shape:
                raise PushRecoveryError(f"torque has {mag.size} values, theta {th_s.size}")
            lim = anderson_limit(torque_name, th_s, w_s, mass, height)
            ok = mag <= lim
            # by how much the samples over T exceed it, and how many are over a T of 0 (where
            # the formula's fast eccentric branch, or the cosine, reaches 0: any torque is over)
            over_pos = ~ok & (lim > 0.0)
            n_zero = int((~ok & (lim <= 0.0)).sum())
            worst = f", at most {float(np.max(mag[over_pos] / lim[over_pos])):.2f} T" if over_pos.any() else ""
            zero = f", {n_zero} where T = 0" if n_zero else ""
            # white and red, black-edged: apart from each other and from the colour map
            # (and for red-green colour blindness)
            ax.scatter(w_s[ok], th_s[ok], s=8, c="white", edgecolors="k", linewidths=0.3, label=f"under T ({ok.sum()})")
            ax.scatter(
                w_s[~ok],
                th_s[~ok],
                s=8,
                c="tab:red",
                edgecolors="k",
                linewidths=0.3,
                label=f"over T ({(~ok).sum()}{worst}{zero})",
            )
    ax.axvline(0.0, color="w", lw=0.8, ls="--", label="ω = 0")
    from matplotlib.lines import Line2D

    handles, _ = ax.get_legend_handles_labels()
    handles.append(Line2D([], [], color="w", lw=0.5, label="contours of T"))
    leg = ax.legend(handles=handles, loc="upper right", fontsize=8, facecolor="0.85")
    leg.get_frame().set_alpha(0.9)
    ax.set_xlabel("ω [rad/s]  (> 0 concentric)")
    ax.set_ylabel("joint angle θ [rad]  (Anderson et al. 2007 convention)")
    ax.set_xlim(w_lo, w_hi)
    ax.set_ylim(th_lo, th_hi)
    ax.set_title(title or f"{torque_name.replace('_', ' ')}: m = {mass:g} kg, h = {height:g} m")
    path = Path(png)
    save_figure(fig, path)
    return path
