"""The push: an external horizontal force on one body, at a chosen height.

Direction convention (that of the human trial data): the angle theta is measured in
the horizontal plane; 90 deg is a push from behind (the body is driven forward, +y),
0 and 180 deg are the two lateral pushes, driving the CoM to -x and +x. The force
direction is therefore d = (-cos theta, sin theta, 0).

The force acts at a point fixed to the body: on its vertical axis at ``point_height``
above the floor in the standing pose. MuJoCo's ``xfrc_applied`` acts at the body CoM, so
the moment (p - c) x F of the offset is added. This is the only force besides gravity
and contacts that acts on the character.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from pushrecovery.errors import (
    PushRecoveryError,
    check_choice,
    check_finite,
    check_instance,
    check_range,
    check_real,
    plain_scalars,
    short_repr,
)
from pushrecovery.push.profile import PROFILES, ForceSeries, Profile, standard_profile

#: largest peak push force [N]: of ``force``, and of a force file's values once scaled
MAX_FORCE = 5000.0
#: push duration [s] of the analytic profiles when none is given
DEFAULT_DURATION = 0.4
#: exponent p of the power-sine profile when none is given
DEFAULT_EXPONENT = 2.0


@dataclass(frozen=True)
class PushConfig:
    """What the push is. Give ``force`` (peak [N]) or ``impulse`` [N·s], not both.

    Attributes:
        force: peak force [N], at most 5000. With neither force nor impulse and a file
            profile, the file's own values are used.
        impulse: total impulse [N·s]; the peak follows from the profile's area (and
            must be at most 5000 N).
        duration: push duration [s]. Not given: 0.4 s for the analytic profiles, and
            for a file profile the file's own length, (n - 1) / ``sample_rate`` for n
            samples; given, the file's series is stretched to it.
        angle: horizontal direction [deg], 90 = from behind (see module docstring).
        start: push onset [s], after the settle phase.
        profile: one of rectangle, triangle, half-sine, power-sine, file.
        file: force series CSV (one value per sample) for ``profile = "file"``; a
            relative path in a scenario file is relative to that file's folder.
        sample_rate: the file's sample rate [Hz].
        body: body pushed.
        point_height: height of the point of application above the floor, standing
            pose [m]; ``None``: on the thorax 0.05 H above its centre (the experiment's
            pole), on another body the middle of its height in the standing pose.
        exponent: p of the power-sine profile sin(pi u)^p [-]. Not given: 2 for the
            power sine and ``None`` for the other profiles, which have no exponent (one
            given with them, 2 included, would be ignored: an error).
    """

    force: float | None = None
    impulse: float | None = None
    duration: float | None = None
    angle: float = 90.0
    start: float = 1.0
    profile: str = "triangle"
    file: str | None = None
    sample_rate: float = 200.0
    body: str = "thorax"
    point_height: float | None = None
    exponent: float | None = None

    def __post_init__(self) -> None:
        from pushrecovery.body import names

        plain_scalars(self)
        check_choice("profile", self.profile, PROFILES)
        check_choice("body", self.body, names.BODIES)
        for name in ("force", "impulse", "duration", "point_height", "exponent"):
            if getattr(self, name) is not None:
                check_real(f"push {name}", getattr(self, name))
        for name in ("angle", "start", "sample_rate"):
            check_real(f"push {name}", getattr(self, name))
        check_range("force sample rate", self.sample_rate, 0.0, 1e6, unit="Hz", lo_open=True)
        if self.force is not None and self.impulse is not None:
            raise PushRecoveryError(
                f"give the push as peak force or as impulse, not both (force={self.force!r}, impulse={self.impulse!r})"
            )
        if self.force is not None:
            check_range("push force", self.force, 0.0, MAX_FORCE, unit="N")
        if self.impulse is not None:
            check_range("push impulse", self.impulse, 0.0, 2000.0, unit="N·s")
        if self.duration is None and self.profile != "file":
            object.__setattr__(self, "duration", DEFAULT_DURATION)
        if self.duration is not None:
            check_range("push duration", self.duration, 0.0, 60.0, unit="s", lo_open=True)
        check_finite("push angle", self.angle)
        check_range("push start", self.start, 0.0, None, unit="s")
        if self.file is not None:
            if isinstance(self.file, os.PathLike):
                object.__setattr__(self, "file", os.fspath(self.file))  # a Path: stored as its string
            if not isinstance(self.file, str):
                raise PushRecoveryError(f"push file = {self.file!r}: must be a path (a string or a Path)")
            try:
                self.file.encode("utf-8")
            except UnicodeEncodeError:
                # bytes that are not UTF-8 in the name: no scenario file (TOML) can hold it
                raise PushRecoveryError(
                    f"push file = {self.file!r}: its name is not valid UTF-8, which a run's scenario.toml cannot "
                    "hold; rename the file"
                ) from None
        if self.profile == "file" and not self.file:
            raise PushRecoveryError("profile 'file' needs a force file: push.file (--force-file PATH)")
        if self.profile != "file" and self.file:
            raise PushRecoveryError(f"a force file was given but the profile is {self.profile!r}: use profile 'file'")
        if self.point_height is not None:
            check_range("push point height", self.point_height, 0.0, None, unit="m", lo_open=True)
        if self.exponent is not None and self.profile != "power-sine":
            raise exponent_error(f"push exponent {self.exponent!r}", self.profile)
        if self.profile == "power-sine":
            if self.exponent is None:
                object.__setattr__(self, "exponent", DEFAULT_EXPONENT)
            check_range("power-sine exponent", self.exponent, 0.05, 100.0)


def exponent_error(what: str, profile: str) -> PushRecoveryError:
    """The error for an exponent (``what``: how it was given) with a profile that has none."""
    return PushRecoveryError(
        f"{what} applies only to the power-sine profile, but the profile is {profile!r}: "
        "use profile 'power-sine' (--profile power-sine) or leave the exponent out"
    )


@dataclass(frozen=True)
class Push:
    """A resolved push: shape, peak [N], duration [s], onset [s], direction, point.

    Build with :func:`resolve_push`. ``local_point`` is the point of application in the
    pushed body's frame [m].
    """

    profile: Profile
    peak: float
    duration: float
    start: float
    direction: np.ndarray  # (3,) unit, horizontal
    body: int
    local_point: np.ndarray  # (3,)
    angle: float

    @property
    def impulse(self) -> float:
        """Requested impulse J = peak · duration · S(1) [N·s]."""
        return self.peak * self.duration * self.profile.area

    @property
    def end(self) -> float:
        """Push end time [s]."""
        return self.start + self.duration

    def force_at(self, t: np.ndarray | float) -> np.ndarray:
        """Force magnitude F(t) [N]."""
        return self.peak * self.profile.value((np.asarray(t) - self.start) / self.duration)

    def mean_force(self, t0: float, t1: float) -> float:
        """Mean force magnitude over [t0, t1] [N]: exact impulse / (t1 - t0)."""
        return float(self.mean_forces(np.array([t0]), t1 - t0)[0])

    def mean_forces(self, t0: np.ndarray, dt: float) -> np.ndarray:
        """:meth:`mean_force` over each interval [t0_i, t0_i + dt] at once [N]."""
        t0 = np.asarray(t0, float)
        c0 = self.profile.cumulative((t0 - self.start) / self.duration)
        c1 = self.profile.cumulative((t0 + dt - self.start) / self.duration)
        return self.peak * self.duration * (c1 - c0) / dt


def direction_vector(angle_deg: float) -> np.ndarray:
    """Unit push direction (3,) for the data's angle convention (90 deg = from behind)."""
    a = np.deg2rad(angle_deg)
    return np.array([-np.cos(a), np.sin(a), 0.0])


def direction_words(angle_deg: float) -> str:
    """Where a push of ``angle_deg`` comes from, in words, for titles: 'from behind',
    'from the right' (0: driving the CoM to -x), 'from the left' (180), 'from behind
    right' (45), 'from behind left' (135), else 'at A deg'."""
    a = float(angle_deg) % 360.0
    names = {
        90.0: "from behind",
        0.0: "from the right",
        180.0: "from the left",
        45.0: "from behind right",
        135.0: "from behind left",
        270.0: "from the front",
    }
    return names.get(round(a, 6), f"at {a:g} deg")


def resolve_push(cfg: PushConfig, character, series: ForceSeries | None = None, gain: float = 1.0) -> Push:
    """Turn a :class:`PushConfig` into a :class:`Push` for ``character``.

    ``series`` is the force file already read (profile 'file'); ``gain`` is the model's
    push gain a_PUSH (1: the physical push), multiplying the force: a number within
    a_PUSH's bounds, 0.2-3.
    """
    check_instance("resolve_push's push", cfg, PushConfig)
    if not callable(getattr(character, "body_id", None)):
        raise PushRecoveryError(f"resolve_push needs a Character (make_character), got {short_repr(character)}")
    gain = check_range("push gain", check_real("push gain", gain), 0.2, 3.0)
    if cfg.profile == "file":
        if series is None:
            from pushrecovery.push.profile import read_force_series

            series = read_force_series(cfg.file, cfg.sample_rate)
        profile = series.profile()
        duration = cfg.duration if cfg.duration is not None else series.duration
        if cfg.force is None and cfg.impulse is None:
            peak = series.peak
        elif cfg.force is not None:
            peak = cfg.force
        else:
            peak = cfg.impulse / (duration * profile.area)
        if not peak <= MAX_FORCE:
            i = int(np.argmax(series.values))
            scaled = (
                f" (a peak of {peak:g} N once scaled to the impulse {cfg.impulse:g} N·s over {duration:g} s)"
                if cfg.impulse is not None
                else ""
            )
            raise PushRecoveryError(
                f"{series.where(i)}: force {series.values[i]:g} N{scaled} is out of range: "
                f"the peak push force must be at most {MAX_FORCE:g} N"
            )
    else:
        profile = standard_profile(cfg.profile, DEFAULT_EXPONENT if cfg.exponent is None else cfg.exponent)
        duration = cfg.duration
        if cfg.force is None and cfg.impulse is None:
            raise PushRecoveryError(
                "give the push as peak force or impulse: push.force [N] or push.impulse [N·s] "
                "(on the command line --force N or --impulse N·s)"
            )
        peak = cfg.force if cfg.force is not None else cfg.impulse / (duration * profile.area)
        if not peak <= MAX_FORCE:
            raise PushRecoveryError(
                f"push impulse {cfg.impulse:g} N·s over {duration:g} s needs a peak force of {peak:g} N with the "
                f"{cfg.profile} profile: the peak push force must be at most {MAX_FORCE:g} N"
            )
    bid = character.body_id(cfg.body)
    d = character.new_data()
    lo, hi = body_vertical_extent(character, bid, d)
    z = cfg.point_height if cfg.point_height is not None else default_point_height(character, cfg.body, lo, hi)
    if not lo <= z <= hi:
        raise PushRecoveryError(
            f"push point height {z:g} m is outside the {cfg.body} "
            f"({_metres(lo)}-{_metres(hi)} m above the floor when standing)"
        )
    world = np.array([d.xpos[bid][0], d.xpos[bid][1], z])
    local = d.xmat[bid].reshape(3, 3).T @ (world - d.xpos[bid])
    return Push(
        profile,
        float(peak) * gain,
        float(duration),
        float(cfg.start),
        direction_vector(cfg.angle),
        int(bid),
        local,
        float(cfg.angle),
    )


def default_point_height(character, body: str, lo: float, hi: float) -> float:
    """Push point height [m] when none is given: on the thorax 0.05 H above its centre
    (the experiment's pole), on another body the middle of its vertical extent
    ``lo``-``hi`` in the standing pose (a point on that body)."""
    from pushrecovery.body import names
    from pushrecovery.body.model import default_push_height

    return default_push_height(character.body.height) if body == names.PUSH_BODY else 0.5 * (lo + hi)


def _metres(z: float) -> str:
    """``z`` [m] to the millimetre for messages, without a '-0.000' (the soles rest
    0.1 mm into the floor)."""
    return f"{round(z, 3) + 0.0:.3f}"


def body_vertical_extent(character, body: int, data) -> tuple[float, float]:
    """Lowest and highest z [m] of ``body``'s collision geoms in the pose of ``data``."""
    import mujoco

    m = character.model
    zs = []
    for g in range(m.ngeom):
        if m.geom_bodyid[g] != body or m.geom_contype[g] == 0:
            continue
        c = data.geom_xpos[g]
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            half = np.abs(data.geom_xmat[g].reshape(3, 3)) @ m.geom_size[g]
            zs += [c[2] - half[2], c[2] + half[2]]
        else:
            r, hl = m.geom_size[g][0], m.geom_size[g][1]
            zs += [c[2] - hl - r, c[2] + hl + r]
    return float(min(zs)), float(max(zs))


def apply_push(push: Push, data, t0: float, t1: float, magnitude: float | None = None) -> np.ndarray:
    """Write the push of interval [t0, t1] into ``data.xfrc_applied``; return force (3,) [N].

    The force is the interval's mean (exact impulse; ``magnitude``: that mean, if already
    computed with :meth:`Push.mean_forces`); the torque is (p - c) x F for the application
    point p and the body CoM c of the current state.
    """
    f = (push.mean_force(t0, t1) if magnitude is None else magnitude) * push.direction
    b = push.body
    r = (data.xpos[b] + data.xmat[b].reshape(3, 3) @ push.local_point - data.xipos[b]).tolist()
    fx, fy, fz = f.tolist()
    out = data.xfrc_applied[b]
    out[:3] = f
    out[3:] = (r[1] * fz - r[2] * fy, r[2] * fx - r[0] * fz, r[0] * fy - r[1] * fx)
    return f
