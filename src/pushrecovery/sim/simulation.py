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

Runs that differ only in their push are the same run until the push acts: the quiet
standing before it (1 s of a trial scenario). :func:`run_shared` simulates those ticks
once and copies the paused run for each push (:meth:`Simulation._fork`); the results are
those of one :meth:`Simulation.run` each, to the last bit.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from pushrecovery.balance.readouts import xcom
from pushrecovery.body.character import Character
from pushrecovery.body.sensors import SensorMap
from pushrecovery.control.base import FALLEN, STANDING, Controller
from pushrecovery.control.pd import PDControl, actuator_gains, set_actuator_gains
from pushrecovery.errors import PushRecoveryError, check_instance, short_repr
from pushrecovery.push.push import Push, PushConfig, apply_push, resolve_push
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
    #: the model as the run left it (a controller sets them; runs on one character share
    #: its model, so a run's own values are kept here): PD gains Kp, Kd (nu,) of the
    #: position actuators [N·m/rad, N·m·s/rad] and the soles' sliding friction [-]
    final_kp: tuple[float, ...] = ()
    final_kd: tuple[float, ...] = ()
    foot_friction: float | None = None


def check_push_window(start: float, end: float, config) -> None:
    """Raise :class:`PushRecoveryError` unless a push from ``start`` to ``end`` [s] lies
    within the run of ``config`` (a :class:`SimConfig`) and after its settle phase."""
    if start >= config.duration:
        raise PushRecoveryError(
            f"push start {start:g} s is at or after the end of the run ({config.duration:g} s): "
            "lengthen the run (--sim-duration) or start the push earlier"
        )
    if end > config.duration + 1e-12:
        raise PushRecoveryError(
            f"push ends at {end:g} s, after the end of the run ({config.duration:g} s): "
            "shorten the push or lengthen the run"
        )
    if start < config.settle:
        raise PushRecoveryError(
            f"push start {start:g} s is inside the settle phase: must be at least {config.settle:g} s"
        )


class Simulation:
    """Runs ``controller`` on ``character`` under an optional ``push``.

    Args:
        character: built character. Its controllers change its model's PD gains and sole
            friction (the run's own values end up in :class:`RunEvents`); a standing
            controller puts the compiled gains and the body's friction back.
        controller: gives a :class:`~pushrecovery.control.base.Command` each tick.
        push: the push (a :class:`~pushrecovery.push.push.PushConfig`, resolved on this
            character as given: :func:`pushrecovery.api.simulate` also scales it by the
            parameters' a_PUSH, this does not; or a resolved
            :class:`~pushrecovery.push.push.Push`), or None for quiet standing.
        config: loop options.
        variability: sensory and motor noise of the run (None or all zero: deterministic).
    """

    def __init__(
        self,
        character: Character,
        controller: Controller,
        push: Push | PushConfig | None,
        config: SimConfig,
        variability: Variability | None = None,
    ):
        check_instance("Simulation character", character, Character, "build one with make_character(body)")
        if not all(callable(getattr(controller, m, None)) for m in ("reset", "control")):
            # a Controller, or any object with its reset(data) and control(data, t) (a wrapper)
            raise PushRecoveryError(
                f"Simulation controller must be a Controller (with reset and control), got {short_repr(controller)}: "
                "build one with make_controller(scenario, character)"
            )
        check_instance("Simulation config", config, SimConfig)
        if variability is not None:
            check_instance("Simulation variability", variability, Variability)
        if isinstance(push, PushConfig):
            push = resolve_push(push, character)
        elif push is not None and not isinstance(push, Push):
            raise PushRecoveryError(f"push must be a PushConfig, a resolved Push or None, not {type(push).__name__}")
        self.character = character
        self.controller = controller
        self.push = push
        self.config = config
        self.variability = variability if variability is not None and variability.active else None
        self.n_sub = substeps(config.control_period, character.physics.timestep)

        if self.variability is not None and self.variability.senses and not getattr(controller, "perceives_com", False):
            raise PushRecoveryError(
                f"velocity / position noise needs a controller that estimates the CoM state (recovery), "
                f"not {type(controller).__name__}"
            )

        if push is not None:
            check_push_window(push.start, push.end, config)

    def run(self, data: mujoco.MjData | None = None) -> tuple[Recording, RunEvents]:
        """Simulate ``config.duration`` seconds from quiet standing (or from ``data``)."""
        run = self._start(data)
        self._advance(run, run.n_ticks)
        return self._finish(run)

    def first_push_tick(self) -> int:
        """Index of the first tick the push acts in (the tick count for no push): every
        tick before it is the same whatever the push's force, length and direction."""
        n_ticks = _tick_count(self.config)
        if self.push is None:
            return n_ticks
        tc = self.config.control_period
        return next((k for k in range(n_ticks) if self.push.start - tc < k * tc), n_ticks)

    # -- the loop, in three parts so that runs can share their first ticks (run_shared)
    def _start(self, data: mujoco.MjData | None) -> _RunState:
        ch, cfg = self.character, self.config
        m = ch.model
        d = data if data is not None else ch.new_data()
        n_ticks = _tick_count(cfg)
        run = _RunState(d=d, n_ticks=n_ticks, t_start=d.time)
        run.rec = Recording.allocate(n_ticks, m.nq, m.nv, m.nsensordata)
        run.pd = PDControl(*actuator_gains(m))
        self.controller.reset(d)
        noise = self.variability
        if noise is not None:
            rng = np.random.default_rng(noise.seed)  # perception draws first each tick, then the motor noise
            run.perception = PerceptionNoise(rng, noise, cfg.control_period) if noise.senses else None
            run.motor = MotorNoise(rng, noise, m.nu, cfg.control_period) if noise.torque_noise > 0.0 else None
        if getattr(self.controller, "perceives_com", False):
            self.controller.perception = run.perception  # None: no noise left over from an earlier run
        run.controller = self.controller
        return run

    def _advance(self, run: _RunState, until: int) -> None:
        """Run the ticks ``run.k`` .. ``until - 1`` (fewer where the run ends)."""
        if run.done:
            return
        ch, cfg = self.character, self.config
        m = ch.model
        d, rec, pd, motor, events, controller = run.d, run.rec, run.pd, run.motor, run.events, run.controller
        tc = cfg.control_period
        n_ticks = run.n_ticks
        sensors = SensorMap.of(m)
        ground = sensors.has_ground
        low_com = cfg.fall_com_fraction * ch.com_height
        stop_at, impulse = run.stop_at, run.impulse
        push = self.push
        push_force = None
        if push is not None:  # mean force of every tick's interval, exact impulse
            push_force = push.mean_forces(np.arange(n_ticks) * tc, tc)
        n_sub = self.n_sub
        t_start = run.t_start
        has_extras = type(controller).extras is not Controller.extras
        extras_names, extras_rows = run.extras_names, run.extras_rows
        com_z = d.subtree_com[0, 2:3]  # view: CoM height of the current step
        dt = m.opt.timestep
        half_dt = 0.5 * dt
        tick_means = cfg.tick_means
        rest_needed = cfg.stop_after_rest  # early stop once at rest after the push
        quiet_from = push.end if push is not None else cfg.settle
        rest2 = cfg.rest_speed**2
        rest_since, rest_at = run.rest_since, run.rest_at
        # the controller's recorded TtBoS, once it reports one
        ttbos = None if extras_names is None else rec.extras.get("step_ttbos_s", rec.extras.get("ttbos_s"))
        i_vel = sensors.com_vel.start
        if ground:
            i_all, i_right, i_left = (sensors.floor_contacts.start, sensors.grf[0].start, sensors.grf[1].start)
            # each foot's force (fx, fy, fz) after its contact flag
            g_r, g_l = slice(i_right + 1, i_right + 4), slice(i_left + 1, i_left + 4)
        done = False
        k = run.k
        # Hot loop: copies into preallocated arrays and the controller's own work only;
        # everything derivable (CoM, feet, angles, XCoM) is computed after the run from
        # the recorded state and sensor values.
        while k < until:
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
            k += 1
            if d.time < t_start + t + half_dt:
                # MuJoCo reset the state (bad acceleration or non-finite numbers).
                events.diverged_time, events.diverged_reason = t, _divergence(d) or "state reset by MuJoCo"
                done = True
                break
            # cheap test first (contact counts, CoM height); the reason only on a fall
            sd = rec.sensordata[k - 1]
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
                done = True
                break
            if rest_needed is not None and t >= quiet_from and rec.state[k - 1] == STANDING:
                # at rest: slow, and not creeping toward the edge of the support (a slow
                # creep can end in a late step: the controller's TtBoS, where it gives one,
                # must be at least REST_TTBOS)
                # and settled: the CoM within REST_DRIFT of where the rest began (a body
                # still creeping back over its feet would end elsewhere)
                v = rec.sensordata[k - 1, i_vel : i_vel + 2]
                slow = v[0] * v[0] + v[1] * v[1] < rest2 and (ttbos is None or ttbos[k - 1] >= REST_TTBOS)
                if not slow:
                    rest_since = None
                elif rest_since is None or math.hypot(*(d.subtree_com[0, :2] - rest_at)) > REST_DRIFT:
                    rest_since, rest_at = t, d.subtree_com[0, :2].copy()
                if rest_since is not None and t - rest_since >= rest_needed - 1e-12:
                    done = True
                    break
            elif rest_needed is not None:
                rest_since = None
            rest_of_tick = k < n_ticks and n_sub > 1  # physics steps left in this tick
            if rest_of_tick and not tick_means:
                # the rest of the tick's physics steps, the first step's values recorded
                # (a reset by MuJoCo in them is seen at the next tick)
                mujoco.mj_step(m, d, nstep=n_sub - 1)
            elif rest_of_tick:
                # the rest of the tick's physics steps, with the torques and the ground
                # reaction forces recorded as their means over all of them: the position
                # actuators' torque changes from step to step and a foot's impact lasts a
                # few steps, so the first step's values alone are not what was applied
                # (the fall and rest checks above have read the first step's)
                tq = rec.torque[k - 1]
                sd_k = rec.sensordata[k - 1]
                sd_now = d.sensordata
                af = d.actuator_force
                n_mean = 1
                for j in range(1, n_sub):
                    mujoco.mj_step(m, d)
                    if d.time < t_start + t + (j + 0.5) * dt:
                        # MuJoCo reset the state in this step (seen at the next tick): leave
                        # its values and the rest out of the tick's means
                        if j < n_sub - 1:
                            mujoco.mj_step(m, d, nstep=n_sub - 1 - j)
                        break
                    n_mean += 1
                    tq += af
                    if ground:
                        sd_k[g_r] += sd_now[g_r]
                        sd_k[g_l] += sd_now[g_l]
                tq *= 1.0 / n_mean
                if ground:
                    sd_k[g_r] *= 1.0 / n_mean
                    sd_k[g_l] *= 1.0 / n_mean
        run.k, run.done = k, done or k >= n_ticks
        run.pd, run.stop_at, run.impulse = pd, stop_at, impulse
        run.rest_since, run.rest_at = rest_since, rest_at
        run.extras_names, run.extras_rows = extras_names, extras_rows

    def _finish(self, run: _RunState) -> tuple[Recording, RunEvents]:
        d, rec, events = run.d, run.rec, run.events
        tc = self.config.control_period
        if events.diverged_time is None:
            bad = _divergence(d)
            if bad is not None:
                events.diverged_time, events.diverged_reason = float(rec.n - 1) * tc, bad
        rec.time[:] = np.arange(run.n_ticks) * tc
        events.warnings = {mujoco.mjtWarning(i).name: int(n) for i, n in enumerate(d.warning.number) if n}
        events.applied_impulse = run.impulse
        m = self.character.model
        kp, kd = actuator_gains(m)
        events.final_kp, events.final_kd = tuple(kp.tolist()), tuple(kd.tolist())
        events.foot_friction = float(m.geom_friction[self.character.foot_geoms[0], 0])
        out = rec.trim()
        derive_series(self.character, out, SensorMap.of(self.character.model))
        return out, events

    def _fork(self, run: _RunState) -> _RunState:
        """A copy of ``run`` (another simulation's, on the same character) that goes on
        under this simulation's push, controller slot and events: MjData, recording,
        controller state, noise generators and the model fields a run writes (actuator
        gains, foot friction) as they were when ``run`` was paused."""
        m = self.character.model
        memo = {id(self.character): self.character, id(m): m}
        fields = (run.d, run.rec, run.pd, run.controller, run.perception, run.motor, run.events, run.extras_rows)
        d, rec, pd, controller, perception, motor, events, rows = copy.deepcopy(fields, memo)
        if rows is not None:  # the named series are views of the row table again
            rec.extras = {a: rows[:, j] for j, a in enumerate(run.extras_names)}
        for name, value in run.model_fields.items():
            getattr(m, name)[:] = value
        self.controller = controller
        return dataclasses.replace(
            run,
            d=d,
            rec=rec,
            pd=pd,
            controller=controller,
            perception=perception,
            motor=motor,
            events=events,
            extras_rows=rows,
            rest_at=None if run.rest_at is None else run.rest_at.copy(),
        )


#: model fields a run writes (PD gains each time the controller changes them, foot
#: friction when a recovery controller is built): restored when a shared run forks
_RUN_MODEL_FIELDS = ("actuator_gainprm", "actuator_biasprm", "geom_friction")


@dataclass
class _RunState:
    """A run paused between two control ticks: ``k`` is the next tick."""

    d: mujoco.MjData
    n_ticks: int
    t_start: float
    k: int = 0
    done: bool = False
    rec: Recording | None = None
    pd: PDControl | None = None
    controller: Controller | None = None
    perception: PerceptionNoise | None = None
    motor: MotorNoise | None = None
    events: RunEvents = field(default_factory=RunEvents)
    stop_at: float | None = None
    impulse: float = 0.0
    rest_since: float | None = None
    rest_at: np.ndarray | None = None
    extras_names: list[str] | None = None
    extras_rows: np.ndarray | None = None
    model_fields: dict[str, np.ndarray] = field(default_factory=dict)


def _tick_count(cfg: SimConfig) -> int:
    return int(math.floor(cfg.duration / cfg.control_period + 1e-9)) + 1


def run_shared(sims: Sequence[Simulation]) -> list[tuple[Recording, RunEvents]]:
    """``[s.run() for s in sims]``, the same to the last bit, with the ticks before the
    first push simulated once.

    The simulations must be of one character with equal loop settings, controllers built
    the same way (the same class and parameters) and the same variability; they may differ
    in their push alone. Until the first push acts every such run is the same, so that
    part is run once (on ``sims[0]``) and copied for each (:meth:`Simulation._fork`). A
    simulation without a push is run on its own.
    """
    sims = list(sims)
    out: list[tuple[Recording, RunEvents] | None] = [None] * len(sims)
    pushed = [i for i, s in enumerate(sims) if s.push is not None]
    for i in sorted(set(range(len(sims))) - set(pushed)):
        out[i] = sims[i].run()
    if not pushed:
        return out
    first = sims[pushed[0]]
    for i in pushed[1:]:
        s = sims[i]
        if not (
            s.character is first.character
            and s.config == first.config
            and type(s.controller) is type(first.controller)
            and getattr(s.controller, "p", None) == getattr(first.controller, "p", None)
            and s.variability == first.variability
        ):
            raise PushRecoveryError("run_shared: the simulations differ in more than their push")
    until = min(sims[i].first_push_tick() for i in pushed)
    prefix = first._start(None)
    first._advance(prefix, until)
    m = first.character.model
    prefix.model_fields = {name: getattr(m, name).copy() for name in _RUN_MODEL_FIELDS}
    for i in pushed:
        run = sims[i]._fork(prefix)
        sims[i]._advance(run, run.n_ticks)
        out[i] = sims[i]._finish(run)
    return out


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
