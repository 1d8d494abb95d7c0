"""The simulation loop: the one place that owns time.

Each control tick of period T_c = n · dt:

    mj_step1                      positions, contacts, CoM of the current state
    record state                  (the recorder reads, never writes)
    outcome checks                fall (body on floor, CoM low), divergence
    controller -> ctrl            targets + feed-forward, eq. 1 via actuators
    push -> xfrc_applied          mean force of [t, t + T_c] (exact impulse)
    mj_step2                      integrate the first physics step
    mj_step x (n - 1)             the rest of the tick, same ctrl and push

Computing the control between ``mj_step1`` and ``mj_step2`` makes the Jacobians and
``subtree_com`` it reads belong to the state being integrated. MuJoCo silently resets a
diverged state (``mjWARN_BADQACC``); the warning counters are checked every tick so
such a run ends as ``diverged`` rather than looking fine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from pushrecovery.balance.readouts import xcom
from pushrecovery.body.character import Character
from pushrecovery.body.sensors import SensorMap
from pushrecovery.control.base import FALLEN, STANDING, Controller
from pushrecovery.control.pd import PDControl, actuator_gains, set_actuator_gains
from pushrecovery.push.push import Push, apply_push
from pushrecovery.sim.config import SimConfig, substeps
from pushrecovery.sim.recording import Recording
from pushrecovery.sim.variability import MotorNoise, PerceptionNoise, Variability

#: smallest time to the support's boundary [s] of a rest that counts for
#: ``SimConfig.stop_after_rest``: the TtBoS the controller's stepping decision acts on
#: (``step_ttbos_s``) where it reports one, else its ``ttbos_s``.
REST_TTBOS = 2.0
#: largest CoM drift [m] over a rest that counts for ``SimConfig.stop_after_rest``.
REST_DRIFT = 0.01


@dataclass
class RunEvents:
    """What happened during a run, beyond the time series."""

    fall_time: float | None = None
    fall_reason: str | None = None
    diverged_time: float | None = None
    diverged_reason: str | None = None
    warnings: dict[str, int] | None = None
    applied_impulse: float = 0.0  # [N·s]


class Simulation:
    """Runs ``controller`` on ``character`` under an optional ``push``.

    Args:
        character: built character (its model is not modified).
        controller: gives a :class:`~pushrecovery.control.base.Command` each tick.
        push: the push, or None for quiet standing.
        config: loop options.
        variability: sensory and motor noise of the run (None or all zero: deterministic).
    """

    def __init__(
        self,
        character: Character,
        controller: Controller,
        push: Push | None,
        config: SimConfig,
        variability: Variability | None = None,
    ):
        self.character = character
        self.controller = controller
        self.push = push
        self.config = config
        self.variability = variability if variability is not None and variability.active else None
        self.n_sub = substeps(config.control_period, character.physics.timestep)
        from pushrecovery.errors import PushRecoveryError

        if self.variability is not None and self.variability.senses and not getattr(controller, "perceives_com", False):
            raise PushRecoveryError(
                f"velocity / position noise needs a controller that estimates the CoM state (recovery), "
                f"not {type(controller).__name__}"
            )

        if push is not None:
            if push.start >= config.duration:
                raise PushRecoveryError(
                    f"push start {push.start:g} s is after the end of the run ({config.duration:g} s)"
                )
            if push.end > config.duration + 1e-12:
                raise PushRecoveryError(
                    f"push ends at {push.end:g} s, after the end of the run ({config.duration:g} s): "
                    "shorten the push or lengthen the run"
                )
            if push.start < config.settle:
                raise PushRecoveryError(
                    f"push start {push.start:g} s is inside the settle phase: must be at least {config.settle:g} s"
                )

    def run(self, data: mujoco.MjData | None = None) -> tuple[Recording, RunEvents]:
        """Simulate ``config.duration`` seconds from quiet standing (or from ``data``)."""
        ch, cfg = self.character, self.config
        m = ch.model
        d = data if data is not None else ch.new_data()
        tc = cfg.control_period
        n_ticks = int(math.floor(cfg.duration / tc + 1e-9)) + 1
        rec = Recording.allocate(n_ticks, m.nq, m.nv, m.nsensordata)
        pd = PDControl(*actuator_gains(m))
        self.controller.reset(d)
        motor = perception = None
        noise = self.variability
        if noise is not None:
            rng = np.random.default_rng(noise.seed)  # perception draws first each tick, then the motor noise
            perception = PerceptionNoise(rng, noise, cfg.control_period) if noise.senses else None
            motor = MotorNoise(rng, noise, m.nu, cfg.control_period) if noise.torque_noise > 0.0 else None
        if getattr(self.controller, "perceives_com", False):
            self.controller.perception = perception  # None: no noise left over from an earlier run
        events = RunEvents()
        sensors = SensorMap.of(m)
        ground = sensors.has_ground
        low_com = cfg.fall_com_fraction * ch.com_height
        stop_at = None
        impulse = 0.0
        push = self.push
        if push is not None:  # mean force of every tick's interval, exact impulse
            push_force = push.mean_forces(np.arange(n_ticks) * tc, tc)
        n_sub = self.n_sub
        t_start = d.time
        controller = self.controller
        has_extras = type(controller).extras is not Controller.extras
        extras_names: list[str] | None = None
        com_z = d.subtree_com[0, 2:3]  # view: CoM height of the current step
        half_dt = 0.5 * m.opt.timestep
        rest_needed = cfg.stop_after_rest  # early stop once at rest after the push
        quiet_from = push.end if push is not None else cfg.settle
        rest2 = cfg.rest_speed**2
        rest_since = rest_at = None
        ttbos = None  # the controller's recorded TtBoS, once it reports one
        i_vel = sensors.com_vel.start
        if ground:
            i_all, i_right, i_left = (sensors.floor_contacts.start, sensors.grf[0].start, sensors.grf[1].start)
        # Hot loop: copies into preallocated arrays and the controller's own work only;
        # everything derivable (CoM, feet, angles, XCoM) is computed after the run from
        # the recorded state and sensor values.
        for k in range(n_ticks):
            t = k * tc
            mujoco.mj_step1(m, d)
            rec.qpos[k] = d.qpos
            rec.qvel[k] = d.qvel
            cmd = controller.control(d, t)
            rec.target[k] = cmd.target
            rec.state[k] = cmd.state if events.fall_time is None else FALLEN
            if has_extras:
                ex = controller.extras()
                if extras_names is None:
                    extras_names = list(ex)
                    # one row per tick; the named series are its columns (views)
                    extras_rows = np.full((n_ticks, len(extras_names)), np.nan)
                    for j, a in enumerate(extras_names):
                        rec.extras[a] = extras_rows[:, j]
                    ttbos = rec.extras.get("step_ttbos_s", rec.extras.get("ttbos_s"))
                extras_rows[k] = [ex[a] for a in extras_names]
            if cmd.kp is not None:
                set_actuator_gains(m, cmd.kp, cmd.kd)
                pd = PDControl(cmd.kp, cmd.kd)
            if motor is None:
                pd.write(d.ctrl, cmd.target, cmd.target_vel, cmd.tau_ff)
            else:  # signal-dependent noise on the last torques, through the actuators
                pd.write(d.ctrl, cmd.target, cmd.target_vel, cmd.tau_ff + motor.torques(d.actuator_force))
            if push is not None:
                if push.start - tc < t < push.end:
                    f = apply_push(push, d, t, t + tc, push_force[k])
                    impulse += float(np.linalg.norm(f)) * tc
                    rec.push_force[k] = f
                else:
                    d.xfrc_applied[push.body] = 0.0
            mujoco.mj_step2(m, d)
            rec.torque[k] = d.actuator_force
            rec.sensordata[k] = d.sensordata
            rec.n = k + 1
            if d.time < t_start + t + half_dt:
                # MuJoCo reset the state (bad acceleration or non-finite numbers).
                events.diverged_time, events.diverged_reason = t, _divergence(d) or "state reset by MuJoCo"
                break
            # cheap test first (contact counts, CoM height); the reason only on a fall
            sd = rec.sensordata[k]
            if (
                events.fall_time is None
                and ground
                and (sd[i_all] - sd[i_right] - sd[i_left] > 0.5 or com_z[0] < low_com)
            ):
                reason = _fall_reason(sensors, sd, float(com_z[0]), low_com)
                if reason is not None:
                    events.fall_time, events.fall_reason = t, reason
                    stop_at = t + cfg.after_fall
            if stop_at is not None and t >= stop_at - 1e-12:
                break
            if rest_needed is not None and t >= quiet_from and rec.state[k] == STANDING:
                # at rest: slow, and not creeping toward the edge of the support (a slow
                # creep can end in a late step: the controller's TtBoS, where it gives one,
                # must be at least REST_TTBOS)
                # and settled: the CoM within REST_DRIFT of where the rest began (a body
                # still creeping back over its feet would end elsewhere)
                v = rec.sensordata[k, i_vel : i_vel + 2]
                slow = v[0] * v[0] + v[1] * v[1] < rest2 and (ttbos is None or ttbos[k] >= REST_TTBOS)
                if not slow:
                    rest_since = None
                elif rest_since is None or math.hypot(*(d.subtree_com[0, :2] - rest_at)) > REST_DRIFT:
                    rest_since, rest_at = t, d.subtree_com[0, :2].copy()
                if rest_since is not None and t - rest_since >= rest_needed - 1e-12:
                    break
            elif rest_needed is not None:
                rest_since = None
            if k < n_ticks - 1 and n_sub > 1:
                mujoco.mj_step(m, d, nstep=n_sub - 1)
        if events.diverged_time is None:
            bad = _divergence(d)
            if bad is not None:
                events.diverged_time, events.diverged_reason = float(rec.n - 1) * tc, bad
        rec.time[:] = np.arange(n_ticks) * tc
        events.warnings = {mujoco.mjtWarning(i).name: int(n) for i, n in enumerate(d.warning.number) if n}
        events.applied_impulse = impulse
        out = rec.trim()
        derive_series(ch, out, sensors)
        return out, events


def _fall_reason(sensors: SensorMap, sd: np.ndarray, com_z: float, low_com: float) -> str | None:
    """Why the character has fallen, or None: a non-foot body on the floor, or a low CoM."""
    if sensors.non_foot_contacts(sd) > 0.5:
        return "a body other than the feet touched the floor"
    if com_z < low_com:
        return f"CoM height {com_z:.3f} m below {low_com:.3f} m"
    return None


def derive_series(ch: Character, rec: Recording, sensors: SensorMap | None = None) -> None:
    """Fill the series computed from recorded state: CoM, joint angles, feet, GRF, XCoM."""
    sensors = sensors or SensorMap.of(ch.model)
    sd = rec.sensordata
    rec.com[:] = sd[:, sensors.com]
    rec.com_vel[:] = sd[:, sensors.com_vel]
    rec.angle[:] = rec.qpos[:, ch.qadr]
    for f in range(2):
        rec.foot_pos[:, f] = sd[:, sensors.sole_pos[f]]
        fwd = sd[:, sensors.foot_fwd[f]]
        rec.foot_yaw[:, f] = np.arctan2(-fwd[:, 0], fwd[:, 1])
        if sensors.has_ground:
            g = sd[:, sensors.grf[f]]
            rec.foot_contact[:, f] = g[:, 0] > 0.5
            rec.grf[:, f] = g[:, 1:4]
    rec.xcom[:] = xcom(rec.com, rec.com_vel, ch.leg_length)


def _divergence(d: mujoco.MjData) -> str | None:
    """Why the state is invalid (MuJoCo warning or non-finite numbers), or None."""
    w = d.warning.number
    if w.any():
        i = int(np.flatnonzero(w)[0])
        return f"MuJoCo warning {mujoco.mjtWarning(i).name}"
    if not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
        return "non-finite state"
    return None
