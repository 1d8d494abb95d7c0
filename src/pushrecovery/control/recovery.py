"""The balance-recovery controller: the paper's full method (§4 feet, §5 full body).

Each control tick (Fig. 2, right):

1. **Balance assessment** — base of support from the soles on the floor, CoM, XCoM,
   DtB, TtBoS, MoS (:mod:`pushrecovery.balance.support`).
2. **Locomotion state machine** — stand, or step with the right / left leg
   (:mod:`pushrecovery.stepping.state_machine`), the leg chosen from where the CoM is
   heading (:mod:`pushrecovery.stepping.leg_choice`); lateral steps are side steps or
   crossover steps.
3. **Foot trajectory** — target and StepTime from the CoM velocity at the trigger
   (eqs. 6-7, :mod:`pushrecovery.stepping.foot_target`) blended with the XCoM predicted
   at touch-down plus a margin (:mod:`pushrecovery.stepping.capture`), swing path and
   height spline (Fig. 5, :mod:`pushrecovery.stepping.swing`), closing step; after a
   step whose lead foot the body carries on over, the trailing leg walks on (ours).
4. **Inverse kinematics** — the swing leg follows the trajectory; the stance leg is
   solved in reverse so the pelvis carries the CoM toward the midpoint of the final foot
   positions (Fig. 6). The angles become PD targets, with stance and swing gain sets.
5. **Full-body control** — Jacobian-transpose torques summed with the PD torques:
   gravity compensation of the upper body and of the swing leg (eqs. 8-10), the body
   weight on the stance leg, velocity compensation and CoM driving (eqs. 11-12) from
   the stance foot to the head (:mod:`pushrecovery.control.wholebody`); in double
   stance velocity compensation through both legs and, once the character has stepped,
   CoM driving toward the hold point, F = a_hold (m/70 kg) (x_hold - x_CoM) (ours,
   :mod:`pushrecovery.control.hold`).

Only joint torques come out; the feet's stickiness S is the shoe-floor friction of the
contact model, set once per run.

:meth:`RecoveryController.control` runs a tick as these steps, one method each:
``_assess`` (1), ``_decide`` (2, with ``_start_step``'s plan, 3), ``_closing_shift`` (the
walk-on and closing steps), then by state ``_double_stance_control`` or ``_swing_control`` (3-5), and
``_send_gains``, ``_target_velocity`` and ``_record_extras``.
"""

from __future__ import annotations

import dataclasses
import math
import operator

import numpy as np

from pushrecovery.balance.readouts import omega0
from pushrecovery.balance.support import BalanceMeasures, balance_measures, hull_and_edges
from pushrecovery.body import anthropometry as A
from pushrecovery.body import names
from pushrecovery.body.character import Character
from pushrecovery.body.joints import DOFS, N_DOF
from pushrecovery.body.model import set_sole_friction
from pushrecovery.body.names import SIDES
from pushrecovery.body.sensors import SensorMap
from pushrecovery.control.base import FALLEN, STANDING, Command, Controller
from pushrecovery.control.gains import gain_scale, joint_kind
from pushrecovery.control.gravity import GravityCompensation
from pushrecovery.control.hold import hold_point
from pushrecovery.control.wholebody import FootRootedChain, com_jacobian
from pushrecovery.ik.leg import LegGeometry, leg_ik
from pushrecovery.params import ModelParams
from pushrecovery.stepping.capture import capture_offset, predicted_xcom, xcom_over_sole
from pushrecovery.stepping.foot_target import StepPlan, heading_frame, plan_step, step_time
from pushrecovery.stepping.leg_choice import LATERAL_RATIO, RESTEP_LATERAL_RATIO, choose_leg, steps_in
from pushrecovery.stepping.state_machine import LocomotionStateMachine, Transition, other
from pushrecovery.stepping.swing import SwingTrajectory, pass_point

_LEG_DOF_NAMES = (
    "hip_{s}_flex",
    "hip_{s}_abd",
    "hip_{s}_rot",
    "knee_{s}_flex",
    "ankle_{s}_flex",
    "ankle_{s}_inv",
    "ankle_{s}_rot",
)


def _rz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


#: the trailing foot lifts for the closing step once the XCoM is this far inside the
#: lead foot's sole [m] (a geometric test: the feet's force sensors chatter after a step)
CLOSING_INSIDE = 0.01
#: longest weight shift before a closing step [s]; past it the feet stay where they are
CLOSING_SHIFT_MAX = 1.5
#: the trailing leg walks on only while the CoM moves toward the lead foot at least this
#: fast [m/s] (the micro-step filter drops the steps of a body slower than about 0.3 m/s)
WALK_ON_SPEED = 0.1
#: ... and once its XCoM is this far inside the lead foot's sole [m]
WALK_ON_INSIDE = 0.01
#: a walk-on step lands this many hip widths beside the lead foot (sole centres): about a
#: walking step's width, narrower than a step out to the side (plan_step: a hip width),
#: so the lead foot's braking does not throw the body sideways (BENCHMARKS.md, "Session 30")
WALK_ON_WIDTH = 0.6
#: ... and only along a forward or backward progression: the feet at least this many times
#: farther apart along the heading than across it (after a side step, or the uncrossing
#: step after a crossover, the trailing leg steps in as the re-step decides)
WALK_ON_FORE_AFT = 1.0


#: fore-aft clearance [foot lengths] between the sole centres where a swing path crosses
#: the stance foot's line (see _around; session 6's DETOUR was a bulge): shank capsules
#: 0.04 H across plus a margin
PASS_CLEARANCE = 0.4


def _max_abs_diff(a: list[float], b: list[float]) -> float:
    """max |a_i - b_i| of two short float lists (plain floats: numpy costs more here)."""
    if len(a) != len(b):
        raise ValueError(f"lists of {len(a)} and {len(b)} values")
    return max(map(abs, map(operator.sub, a, b)))


def _finite(x: float) -> float:
    """A recorded value: +-inf as +-99."""
    return x if math.isfinite(x) else (99.0 if x > 0 else -99.0)


def _cross(a, b) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _yaw_of(R: np.ndarray) -> float:
    """Heading of a frame whose y axis is 'forward' (0: facing +y)."""
    return math.atan2(-R[0, 1], R[1, 1])


@dataclasses.dataclass(slots=True)
class _Tick:
    """What a control tick reads of the body (:meth:`RecoveryController._assess`)."""

    com: np.ndarray  # (3,) CoM [m] (as perceived)
    vel: np.ndarray  # (3,) CoM velocity [m/s] (as perceived)
    grounded: dict[str, bool]  # each foot counts as support
    fz: dict[str, float]  # each foot's vertical load [N]
    sole: dict[str, np.ndarray]  # each sole's centre [m]
    bm: BalanceMeasures
    fallen: bool
    step_done: bool  # the swing foot has landed (or the swing has run out)


def stickiness_friction(S: float, base: float) -> float:
    """Shoe-floor sliding friction for stickiness S: mu = 2 (1 - S) mu_0, at least 0.05."""
    return max(0.05, 2.0 * (1.0 - S) * base)


class RecoveryController(Controller):
    """Stand, step and recover (paper §4-5) with the parameters ``params``.

    The CoM state it reads can carry sensory noise (``perception``, set by the
    simulation from the run's :class:`~pushrecovery.sim.variability.Variability`).

    Args:
        character: the built character; its foot friction is set from ``params.S``.
        params: the model parameters.
    """

    perceives_com = True

    def __init__(self, character: Character, params: ModelParams, settle: float = 0.5, control_period: float = 0.005):
        self.ch = character
        self.settle = settle
        self.p = params
        m = character.model
        H, M = character.body.height, character.body.mass
        self.H, self.M = H, M
        self.sensors = SensorMap.of(m)
        # each foot's contact-flag address (None without a floor) and sole-centre slice
        self._grf_at = tuple(g.start for g in self.sensors.grf) if self.sensors.has_ground else (None, None)
        self._sole_at = self.sensors.sole_pos
        self._bos_key_idx = np.array(
            [sl.start + i for sl in (*self.sensors.sole_pos, *self.sensors.foot_fwd) for i in (0, 1)]
        )
        dof_index = {int(a): i for i, a in enumerate(character.dadr)}
        self.leg_idx = {
            s: np.array([dof_index[int(m.joint(n.format(s=s)).dofadr[0])] for n in _LEG_DOF_NAMES]) for s in SIDES
        }
        self.geom = LegGeometry((A.HIP_HEIGHT - A.KNEE_HEIGHT) * H, (A.KNEE_HEIGHT - A.ANKLE_HEIGHT) * H)
        self.hip_off = {s: np.array([(1 if s == "r" else -1) * A.HIP_JOINT_X * H, 0.0, 0.0]) for s in SIDES}
        self.hip_width = 2 * A.HIP_JOINT_X * H
        flen = A.segment("foot").length * H
        self.foot_length = flen
        self.sole_local = np.array([0.0, (0.5 - A.HEEL_FRACTION) * flen, -A.ANKLE_HEIGHT * H])
        self.foot_body = {s: m.body(f"foot_{s}").id for s in SIDES}
        self.foot_geom = {s: m.geom(f"foot_{s}_geom").id for s in SIDES}
        self.thigh_body = {s: m.body(f"thigh_{s}").id for s in SIDES}
        self.leg_mass = float(m.body_subtreemass[self.thigh_body["r"]])  # thigh + shank + foot [kg]
        self.hip_jnt = {s: np.array([m.joint(f"hip_{s}_{a}").id for a in ("flex", "abd", "rot")]) for s in SIDES}
        sx, sy, sz = m.geom_size[self.foot_geom["r"]]
        self.foot_half = (float(sx), float(sy))
        self.corners_local = np.array([[x, y, -sz] for x in (-sx, sx) for y in (-sy, sy)])  # (4, 3)
        self._corners = [tuple(float(v) for v in c) for c in self.corners_local]
        self.pelvis = m.body(names.ROOT_BODY).id
        self.omega0 = omega0(character.leg_length)
        self.pelvis_z0 = float(character.qpos_stand[2])
        # stance legs: straight in double support (targets at full reach; in quiet standing
        # the knees settle 2 deg off their stops, held by their PD, the stops carrying
        # nothing), slightly bent (about 7 deg) in single support
        self.reach_double = self.geom.reach
        self.reach_single = 0.998 * self.geom.reach
        self.k_pelvis = 0.5  # fraction of the CoM error the stance IK moves the pelvis by
        self.tau_ds = 0.3  # time constant of the double-stance pelvis target [s]
        self.ctrl_dt = control_period  # [s]
        self.com_off0 = None
        # gains: stance and swing sets, (25,) each
        skp, skd = gain_scale(M, H)
        kp_st = np.array([params.gains(joint_kind(d.joint))[0] for d in DOFS]) * skp
        kd_st = np.array([params.gains(joint_kind(d.joint))[1] for d in DOFS]) * skd
        kp_sw, kd_sw = kp_st.copy(), kd_st.copy()
        for s in SIDES:
            for i, joint in zip(self.leg_idx[s], ("hip",) * 3 + ("knee",) + ("ankle",) * 3, strict=True):
                kp_sw[i], kd_sw[i] = params.gains(joint, swing=True)
                kp_sw[i] *= skp
                kd_sw[i] *= skd
        self.kp_stance, self.kd_stance = kp_st, kd_st
        self.kp_swing, self.kd_swing = kp_sw, kd_sw
        upper = [m.body(n).id for n in names.UPPER_BODY]
        self.upper_gc = GravityCompensation(m, upper, character.dadr)
        self.upper_idx = np.array([dof_index[int(a)] for a in self.upper_gc.dofs])
        self.leg_gc = {}
        for s in SIDES:
            gc = GravityCompensation(m, [m.body(b).id for b in names.leg_bodies(s)], character.dadr)
            self.leg_gc[s] = (gc, np.array([dof_index[int(a)] for a in gc.dofs]))
        self.chain = {s: FootRootedChain(m, s, dof_index) for s in SIDES}
        self._jcom = np.empty((3, m.nv))
        self.weight = M * 9.81
        self.k_vel = params.a_VEL * M / 70.0
        self.k_vel_swing = self.k_vel * params.vel_comp_in_swing  # eq. 11 while a leg swings
        self.k_vel_first_swing = self.k_vel_swing * params.vel_comp_in_first_swing  # ... the first step's
        self.k_com = params.a_CoM * M / 70.0
        self.k_hold = params.a_hold * M / 70.0
        mu = stickiness_friction(params.S, character.body.friction)
        set_sole_friction(m, character.foot_geoms, mu)
        self.sm = LocomotionStateMachine(params.T, params.restep_mos)
        self._extras: dict[str, float] = {}
        self.reset(None)

    # -- bookkeeping -------------------------------------------------------------------
    def reset(self, data) -> None:
        self.sm.reset()
        self.plan: StepPlan | None = None
        self.traj: SwingTrajectory | None = None
        self.last_swing: str | None = None
        self.planted_yaw = {s: 0.0 for s in SIDES}
        self.planted_xy: dict[str, np.ndarray] = {}
        self.closed = False  # one closing step per recovery
        self._walk_tried = False  # the walk-on test has decided since the last touch-down
        self._shift: str | None = None  # trailing foot of a weight shift before a closing step
        self._shift_t0 = 0.0
        self._decided: float | None = None  # when a step from standing was decided (step_delay)
        self.n_steps = 0
        self.step_kinds: list[str] = []
        self.com_start = None
        self.yaw = 0.0
        self._gains_sent = "unset"  # the first tick always sends the stance gains
        self._ds_key = None  # cache of the double-stance targets
        self._static_targets = False
        self._ds_pel = None  # the double-stance pelvis target, sliding to the feet's midpoint
        self._hold: float | None = None  # after a step, once slow: where along the feet's line the CoM stays
        self._bos_key = None  # cache of the support polygon
        self._bos_flags = None
        self._bos = np.zeros((0, 2))
        self._bos_edges = None
        self._ds_idx = np.concatenate([self.leg_idx["r"], self.leg_idx["l"]])
        self._ds_target = None
        self._cmd = Command(np.zeros(N_DOF), None, np.zeros(N_DOF), STANDING)
        self._target_vel = np.zeros(N_DOF)
        self._prev_target = None
        self._prev_state = None
        self._prev_t = None

    def extras(self) -> dict[str, float]:
        return self._extras

    # -- readouts ----------------------------------------------------------------------
    def _feet(self, d):
        sd = d.sensordata
        grounded, fz, sole = {}, {}, {}
        swing = self.sm.swing if self.traj is not None else None
        for k, s in enumerate(SIDES):
            a = self._grf_at[k]
            if a is not None:
                found, f_z = sd[a], sd[a + 3]
            else:
                found = f_z = 0.0
            fz[s] = max(float(f_z), 0.0)
            sole[s] = sd[self._sole_at[k]]
            if s == swing or found > 0.5:
                grounded[s] = found > 0.5
            else:
                # a stance foot counts as support while a sole corner is within 5 mm of the
                # floor: contacts flicker on a rocking foot, the support does not
                g = self.foot_geom[s]
                low = d.geom_xpos[g][2] + float(np.min(self.corners_local @ d.geom_xmat[g][6:9]))
                grounded[s] = low < 0.005
        return grounded, fz, sole

    def _foot_yaw(self, d, side: str) -> float:
        """Heading of a foot [rad] (0: facing +y)."""
        return _yaw_of(d.xmat[self.foot_body[side]].reshape(3, 3))

    def _support(self, d, grounded) -> np.ndarray:
        """Convex hull of the grounded soles' corners (cached while the feet are still)."""
        key = d.sensordata[self._bos_key_idx].tolist()  # soles' centres and forward axes, (x, y) each
        flags = (grounded["r"], grounded["l"])
        for k, g in enumerate(flags):
            if not g:  # a foot in the air does not change the support
                key[k * 2 : k * 2 + 2] = (0.0, 0.0)
                key[4 + k * 2 : 6 + k * 2] = (0.0, 0.0)
        old = self._bos_key
        if old is not None and flags == self._bos_flags and _max_abs_diff(key, old) < 2e-4:
            return self._bos
        self._bos_flags = flags
        pts = []
        for s in SIDES:
            if grounded[s]:
                g = self.foot_geom[s]
                cx, cy, _ = d.geom_xpos[g].tolist()
                r = d.geom_xmat[g].tolist()  # row-major 3x3: rows 0 and 1 give x and y
                for lx, ly, lz in self._corners:
                    pts.append((cx + r[0] * lx + r[1] * ly + r[2] * lz, cy + r[3] * lx + r[4] * ly + r[5] * lz))
        self._bos, self._bos_edges = hull_and_edges(pts) if pts else (np.zeros((0, 2)), None)
        self._bos_key = key
        return self._bos

    # -- decisions ---------------------------------------------------------------------
    def _choose(self, vel, fz, sole, com) -> tuple[str, bool]:
        """Swing leg and whether the step is a crossover, from where the CoM heads
        (:func:`pushrecovery.stepping.leg_choice.choose_leg`)."""
        ratio = RESTEP_LATERAL_RATIO if self.sm.stepped else LATERAL_RATIO
        # Only the first step of a response may cross over (people's CrossoverIndex marks
        # that step). A step from standing after a step never does, as a re-step at a
        # touch-down never does. With every lateral first step a crossover, letting later
        # steps of a slow body cross over too made 43 +- 6 falls of the 214 high side and
        # oblique trials, against 15 +- 3 (BENCHMARKS.md, "Session 31").
        cross_speed = math.inf if self.sm.stepped else self.p.crossover_speed
        return choose_leg(vel, sole, com, fz, self.yaw, self.hip_width, ratio, cross_speed)

    def _start_step(self, side, crossover, t, d, com, vel, sole, closing=False, must_step=False, walk_on=False):
        stance = other(side)
        if closing:
            # Under the body: on one foot the CoM, behind the lead foot by x0, falls back
            # as x0 cosh(omega0 T) during the swing; the trailing foot lands there (and
            # never past where it is), a hip width beside the lead foot.
            fwd, right = heading_frame(self.yaw)
            sign = 1.0 if side == "r" else -1.0
            duration = step_time(self.p.a2, self.p.b2, 0.5)
            lead = d.xpos[self.foot_body[stance]][:2]
            x0 = float((com[:2] - self.com_rel0 - lead) @ fwd)
            x_land = x0 * math.cosh(self.omega0 * duration)
            x_trail = float((d.xpos[self.foot_body[side]][:2] - lead) @ fwd)
            x_land = min(max(x_land, min(x_trail, 0.0)), max(x_trail, 0.0))
            target = sole[stance][:2] + sign * self.hip_width * right + x_land * fwd
            plan = StepPlan(side, sole[side][:2].copy(), target, duration, False, True)
        else:
            plan = plan_step(
                side,
                sole[side][:2],
                sole[stance][:2],
                vel[:2],
                self.H,
                self.yaw,
                self.p.a1,
                self.p.a2,
                self.p.b2,
                self.hip_width,
                self.foot_length,
                crossover,
                capture=self._capture(
                    com, vel, sole[stance], step_time(self.p.a2, self.p.b2, float(np.hypot(*vel[:2])))
                ),
            )
            if not crossover and self._steps_in(side, vel):
                # Going beyond the paper: a step-in, the trailing leg stepping toward the
                # stance foot while the CoM moves that way (from a wide stance, before the
                # stance foot steps out again), is as quick as eq. 7 allows (its time at
                # zero speed, a2): eq. 7's time grows with the speed, and a 0.4 s step-in
                # let the body pass over the stance foot before the next step could start.
                # (BENCHMARKS.md, "Session 19": 2 runs of validate never came to rest)
                plan = dataclasses.replace(plan, duration=step_time(self.p.a2, self.p.b2, 0.0))
            if walk_on:
                plan = dataclasses.replace(
                    plan, target=self._walk_on_target(side, plan.target, sole[stance]), walk_on=True
                )
            if plan.duration < self.p.T_f:
                if not must_step:
                    return False  # micro-step filter
                # the CoM is outside the support: a slow body must step too, taking T_f
                plan = dataclasses.replace(plan, duration=self.p.T_f)
        self.plan = plan
        self._decided = None
        self._ds_pel = None
        self._hold = None
        self.last_swing = side
        if not closing:
            self.closed = False
            self._walk_tried = False
        self.traj = SwingTrajectory(plan, t, self.H, self.p.H_s, self.yaw, around=self._around(plan, sole[stance]))
        self.com_start = com.copy()
        self.n_steps += 1
        self.step_kinds.append("closing" if closing else ("crossover" if crossover else "side"))
        return True

    def _steps_in(self, side: str, vel) -> bool:
        """Whether a step of ``side`` is a step-in (:func:`pushrecovery.stepping.leg_choice.steps_in`)."""
        return steps_in(side, vel, self.yaw)

    def _capture(self, com, v_body, stance_sole, t_remaining: float):
        """(XCoM predicted at touch-down, margin, weight) for :func:`plan_step`
        (:mod:`pushrecovery.stepping.capture`; the margins scale with H / 1.75 m)."""
        xi = predicted_xcom(com, v_body, stance_sole, self.yaw, self.foot_half, self.omega0, t_remaining)
        scale = self.H / 1.75
        margin = capture_offset(v_body, self.yaw, scale * self.p.capture_margin, scale * self.p.capture_margin_side)
        return xi, margin, self.p.w_capture

    def _over_sole(self, com, vel, sole_xy) -> bool:
        """XCoM inside the sole rectangle at ``sole_xy``, by CLOSING_INSIDE."""
        return xcom_over_sole(com, vel, sole_xy, self.yaw, self.foot_half, self.omega0, CLOSING_INSIDE)

    def _around(self, plan: StepPlan, stance_sole: np.ndarray) -> float | None:
        """Fore-aft offset from the start [m] of the point where the swing path crosses the
        stance foot's line (:func:`~pushrecovery.stepping.swing.pass_point`, with the
        clearance PASS_CLEARANCE foot lengths), or None for a straight path."""
        fwd, right = heading_frame(self.yaw)
        s0, s1 = plan.start - stance_sole[:2], plan.target - stance_sole[:2]
        f0 = float(s0 @ fwd)
        f = pass_point(f0, float(s1 @ fwd), float(s0 @ right), float(s1 @ right), PASS_CLEARANCE * self.foot_length)
        return None if f is None else f - f0

    # -- the tick ----------------------------------------------------------------------
    def control(self, d, t: float) -> Command:
        """One tick of the paper's flowchart (module docstring): assess the balance, decide
        on a step, then the targets and torques of the state the machine is in."""
        cmd = self._cmd
        tick = self._assess(d, t)
        self._decide(d, t, tick)
        self._closing_shift(d, t, tick)
        target = cmd.target
        self._static_targets = False
        tau = cmd.tau_ff
        tau[:] = 0.0
        tau[self.upper_idx] = self.upper_gc.hinge_torques(d)
        state = self.sm.state
        x_sole = None
        if state == FALLEN:
            target[:] = 0.0
        elif state == STANDING:
            self._double_stance_control(d, target, tau, tick)
        else:
            x_sole = self._swing_control(d, t, target, tau, tick)
        self._send_gains(cmd, state)
        self._target_velocity(cmd, target, state, t)
        cmd.state = state
        self._record_extras(tick.bm, state, x_sole)
        return cmd

    def _assess(self, d, t: float) -> _Tick:
        """Balance assessment (step 1): the CoM state (as perceived), the feet, the support
        and its measures, whether the body has fallen and whether the swing foot is down."""
        com = d.subtree_com[0].copy()
        vel = d.sensordata[self.sensors.com_vel].copy()
        grounded, fz, sole = self._feet(d)
        if t == 0.0 or self.com_off0 is None:
            ankles = 0.5 * (d.xpos[self.foot_body["r"]][:2] + d.xpos[self.foot_body["l"]][:2])
            self.com_off0 = d.xpos[self.pelvis][:2] - com[:2]  # pelvis relative to CoM
            self.com_rel0 = com[:2] - ankles  # CoM relative to the ankles' midpoint
            self.planted_yaw = {s: self._foot_yaw(d, s) for s in SIDES}
            self.yaw = 0.5 * (self.planted_yaw["r"] + self.planted_yaw["l"])
        if self.perception is not None:
            # from here on the CoM state as perceived (sensory noise); the standing
            # posture above is the body's own
            self.perception.apply(com, vel)
        poly = self._support(d, grounded)
        bm = balance_measures(poly, com, vel, self.omega0, self._bos_edges, trusted=True)
        fallen = com[2] < 0.75 * self.ch.com_height
        step_done = False
        if self.traj is not None:
            phi = self.traj.phase(t)
            sw = self.plan.side
            step_done = (phi >= 0.6 and grounded[sw]) or phi >= 2.0
        if t < self.settle or not self.sensors.has_ground:
            bm = dataclasses.replace(bm, ttbos=math.inf)  # no stepping while settling, or in space
        return _Tick(com, vel, grounded, fz, sole, bm, fallen, step_done)

    def _decide(self, d, t: float, tick: _Tick) -> None:
        """The locomotion state machine (step 2): start a step (leg, crossover or not, its
        plan: step 3), end one, and re-plant the feet where a swing foot has landed."""
        p = self.p
        com, vel, fz, sole, bm, fallen = tick.com, tick.vel, tick.fz, tick.sole, tick.bm, tick.fallen
        prev = self.sm.state
        lift = False  # a step decided step_delay ago lifts off now
        if prev == STANDING and p.step_delay > 0.0 and not fallen:
            # Going beyond the paper (which lifts the foot at the decision): a step from
            # standing lifts off step_delay after it is decided (TtBoS < T), and the
            # decision stands even if the body slows meanwhile; leg, target and StepTime
            # are chosen at lift-off from the state then (the micro-step filter too).
            if self._decided is None and self.sm.wants_step(bm.ttbos, bm.mos):
                self._decided = t
            lift = self._decided is not None and t - self._decided >= p.step_delay - 1e-9
        if prev == STANDING:
            # the leg is chosen only when a step will start (restep gate: the state machine)
            starts = lift or (self._decided is None and self.sm.wants_step(bm.ttbos, bm.mos))
            side, cross = self._choose(vel, fz, sole, com) if starts else ("r", False)
        else:
            side, cross = (other(self.sm.swing), None) if self.sm.swing else ("r", False)
        if lift:
            self._decided = None
            self.sm.begin(side)
            tr = Transition(start=True, side=side)
        elif self._decided is not None:
            tr = self.sm.update(math.inf, tick.step_done, fallen, side, bm.mos)  # deciding: no step yet
        else:
            tr = self.sm.update(bm.ttbos, tick.step_done, fallen, side, bm.mos)
        if tr.start:
            if cross is None:  # a re-step with the other leg: never a crossover
                cross = False
            # the micro-step filter passes over a slow body whose CoM has left the
            # support (DtB < 0): it falls unless it steps, however slowly it moves
            if not self._start_step(tr.side, cross, t, d, com, vel, sole, must_step=not bm.inside):
                self.sm.cancel()
                self.traj = None
        elif tr.stop:
            self.traj = None
            self.plan = None
        if (tr.start or tr.stop) and prev not in (STANDING, FALLEN):
            # The swing foot has landed: both feet are planted where they are, at their
            # headings, and the body takes the feet's mean heading. The stance foot too
            # (going beyond the paper; until session 22 only the landed foot): under the
            # swing it may have pivoted (13 deg in GEC0801A PH90_2) or slid, and the
            # legs' IK, holding its old pose, then twisted it back against the floor in
            # the double stance (its ankle rotation at its torque limit for seconds) and
            # the body crept off its hold point and stepped again (BENCHMARKS.md,
            # "Session 23"). Under a swing the stance foot's planted point still holds.
            for s in SIDES:
                self.planted_yaw[s] = self._foot_yaw(d, s)
                self.planted_xy[s] = d.xpos[self.foot_body[s]][:2].copy()
            self.yaw = 0.5 * (self.planted_yaw["r"] + self.planted_yaw["l"])

    def _closing_shift(self, d, t: float, tick: _Tick) -> None:
        """The walk-on and closing steps (step 3, ours): after a step, while the body
        carries on over its lead foot, the trailing leg's step on (:meth:`_walks_on`);
        once the body has come to rest after its steps with the feet far apart, a weight
        shift onto the lead foot, then the trailing foot's step (see :meth:`_start_step`)."""
        com, vel, grounded, sole = tick.com, tick.vel, tick.grounded, tick.sole
        if self.sm.state != STANDING:
            self._shift = None  # a new step interrupts a weight shift
        elif self._shift is not None:
            trail = self._shift
            if self._over_sole(com, vel, sole[other(trail)]) and grounded[other(trail)]:
                # the XCoM is over the lead foot: the trailing foot comes up under the body
                self._shift = None
                self.sm.begin(trail)
                self._start_step(trail, False, t, d, com, vel, sole, closing=True)
            elif t - self._shift_t0 > CLOSING_SHIFT_MAX:
                self._shift = None  # the weight never left the trailing foot: stay as we are
        elif not self._walk_tried and self._walks_on(com, vel, grounded, sole):
            # Walking on (going beyond the paper): people carried on over their lead
            # foot after a step and brought the trailing leg through, ending farther than
            # the body that stopped behind its lead foot (BENCHMARKS.md, "Session 30").
            # The trailing leg's step is planned as any other (eqs. 6-7 with the capture
            # target), and the micro-step filter still drops a slow one; tried once per
            # touch-down.
            self._walk_tried = True
            trail = other(self.last_swing)
            self.sm.begin(trail)
            if not self._start_step(trail, False, t, d, com, vel, sole, walk_on=True):
                self.sm.cancel()
                self.traj = None
        elif self.sm.stepped and not self.closed and tick.bm.ttbos >= self.p.T and float(np.hypot(*vel[:2])) < 0.05:
            gap = float(np.linalg.norm(sole["r"][:2] - sole["l"][:2]))
            if gap > self.p.closing_distance * self.H and grounded["r"] and grounded["l"] and self.last_swing:
                # Closing step (see _start_step), after a weight shift: the pelvis first
                # carries the CoM over the lead foot (_double_stance), and the trailing foot
                # lifts only once the XCoM is over the lead sole (_over_sole). Lifting a
                # loaded foot (the closing step of session 3) tipped a body in a wide stance
                # over toward it.
                self.closed = True
                self._shift, self._shift_t0 = other(self.last_swing), t

    def _walk_on_target(self, side: str, target: np.ndarray, lead_sole: np.ndarray) -> np.ndarray:
        """Where a walk-on step of ``side`` lands: as far along the heading from the lead
        foot as ``target`` (eqs. 6-7 with the capture target), WALK_ON_WIDTH hip widths
        beside it on the swing leg's own side."""
        fwd, right = heading_frame(self.yaw)
        sign = 1.0 if side == "r" else -1.0
        f = float((target[:2] - lead_sole[:2]) @ fwd)
        return lead_sole[:2] + f * fwd + sign * WALK_ON_WIDTH * self.hip_width * right

    def _walks_on(self, com, vel, grounded, sole) -> bool:
        """Whether the trailing leg steps on: after a step that was not a crossover, both
        feet down and farther apart than walk_on_gap H (more along the heading than across
        it, WALK_ON_FORE_AFT), the CoM moving toward the lead foot at WALK_ON_SPEED or more,
        and its XCoM over the lead sole (by WALK_ON_INSIDE)."""
        if not (self.sm.stepped and self.last_swing and grounded["r"] and grounded["l"]):
            return False
        if self.step_kinds[-1] == "crossover":
            return False  # the legs are crossed: the re-step uncrosses them
        lead = sole[self.last_swing][:2]
        gap = lead - sole[other(self.last_swing)][:2]
        L = float(np.hypot(*gap))
        if L < self.p.walk_on_gap * self.H or float(vel[:2] @ gap) < WALK_ON_SPEED * L:
            return False
        fwd, right = heading_frame(self.yaw)
        if abs(float(gap @ fwd)) < WALK_ON_FORE_AFT * abs(float(gap @ right)):
            return False
        return xcom_over_sole(com, vel, lead, self.yaw, self.foot_half, self.omega0, WALK_ON_INSIDE)

    def _double_stance_control(self, d, target, tau, tick: _Tick) -> None:
        """Both feet down (steps 4-5): the legs' targets for the hold point, and velocity
        compensation (and after a step CoM driving toward the hold point) through both
        stance chains."""
        p = self.p
        com, vel, fz = tick.com, tick.vel, tick.fz
        hold = self._double_stance(d, target, com, vel)
        wsum = fz["r"] + fz["l"]
        w = {s: (fz[s] / wsum if wsum > 1e-6 else 0.5) for s in SIDES}
        # double support: the straight legs carry the weight, as in quiet standing
        # (their knees held by the PD just off the stops); velocity compensation acts through both chains, and after
        # a step CoM driving toward the hold point too (going beyond the paper, whose
        # eq. 12 acts only while stepping: with the PD targets alone, a body in a wide
        # or staggered stance crept off its hold point at 2-6 cm/s for seconds, the
        # ankles' stiffness barely above gravity's toppling stiffness m g / h there)
        # before the first step only a fraction of it (vel_comp_before_step; ours, the
        # paper's 1 resists the push with the whole body from its first instant)
        kv = self.k_vel if self.sm.stepped else self.k_vel * p.vel_comp_before_step
        f_vel = np.array([-kv * vel[0], -kv * vel[1], 0.0])
        if self.sm.stepped:
            f_vel[0] += self.k_hold * (hold[0] - com[0])
            f_vel[1] += self.k_hold * (hold[1] - com[1])
        if math.hypot(f_vel[0], f_vel[1]) > 1.0:  # below 1 N: not worth a Jacobian
            jcom = com_jacobian(self.ch.model, d, self._jcom)
            for s in SIDES:
                if w[s] > 0:
                    t_leg, t_tr = self.chain[s].torques(d, w[s] * f_vel, jac=self.chain[s].jacobian(d, jcom))
                    tau[self.chain[s].leg_idx] += t_leg
                    tau[self.chain[s].trunk_idx] += t_tr

    def _swing_control(self, d, t: float, target, tau, tick: _Tick) -> np.ndarray:
        """One foot in the air (steps 3-5): the swing foot's target re-evaluated, its leg's
        IK along the swing path, the stance leg's reverse IK, and the torques of the swing
        leg's gravity compensation, of the stance hip against the swing and of eqs. 11-12
        through the stance chain. Returns the swing sole's point on the path (3,) [m]."""
        p = self.p
        com, vel, sole = tick.com, tick.vel, tick.sole
        Rp = d.xmat[self.pelvis].reshape(3, 3)
        ppos = d.xpos[self.pelvis]
        sw = self.sm.swing
        st = other(sw)
        if not self.plan.closing and self.traj.phase(t) < 0.7:
            # Going beyond the paper, which fixes the target at the trigger: eq. 6 is
            # re-evaluated until 70% of the swing, so a push that goes on after the
            # trigger still gets a step long enough. The velocity is that of the body
            # without the swing leg: the leg's own motion would feed back into its target.
            v_body = self._body_velocity(d, vel, sw)
            new = plan_step(
                sw,
                self.plan.start,
                sole[st][:2],
                v_body,
                self.H,
                self.yaw,
                p.a1,
                p.a2,
                p.b2,
                self.hip_width,
                self.foot_length,
                self.plan.crossover,
                capture=self._capture(com, v_body, sole[st], self.plan.duration * (1.0 - self.traj.phase(t))),
            )
            self.traj.retarget(self._walk_on_target(sw, new.target, sole[st]) if self.plan.walk_on else new.target)
            self.plan = self.traj.plan
        x_sole = self.traj.position(t)
        yaw_f = self.yaw
        Rfd = _rz(yaw_f)
        ankle_w = x_sole - Rfd @ self.sole_local
        hip_w = ppos + Rp @ self.hip_off[sw]
        rel = ankle_w - hip_w
        lim = 0.98 * self.geom.reach
        if rel @ rel > lim**2 and abs(rel[2]) < lim:
            # out of reach: keep the height (the foot must reach the floor) and shorten
            # the horizontal distance, rather than stopping the foot in the air
            rel[:2] *= math.sqrt(lim**2 - rel[2] ** 2) / math.hypot(rel[0], rel[1])
        sol = leg_ik(self.geom, Rp.T @ rel, Rp.T @ Rfd, sw, min_knee=0.05)
        target[self.leg_idx[sw]] = sol.as_array()
        phi = min(max(self.traj.phase(t), 0.0), 1.0)
        # final foot positions as ankle points (the soles' centres lie ahead of them)
        ank_target = self.plan.target - (Rfd @ self.sole_local)[:2]
        mid = 0.5 * (d.xpos[self.foot_body[st]][:2] + ank_target) + self.com_rel0
        com_des = (1 - phi) * self.com_start[:2] + phi * mid
        # Reverse IK of the stance leg for an upright pelvis where it is now, moved by
        # part of the CoM error toward the CoM path: the hip holds the pelvis upright,
        # the ankle follows the body (it cannot hold a falling body anyway: its torque
        # is limited by the foot's size) and is nudged toward the CoM target.
        pel_xy = ppos[:2] + self.k_pelvis * (com_des - com[:2])
        self._stance_leg(st, pel_xy, d, target, self.reach_single, z_max=self.pelvis_z0)
        gc, idx = self.leg_gc[sw]
        tau[idx] += gc.hinge_torques(d)
        tau[self.leg_idx[st][:3]] += self._hip_reaction(d, sw, st)
        v_body = self._body_velocity(d, vel, sw)
        # eq. 12's CoM driving and eq. 11's velocity compensation, the latter scaled by
        # vel_comp_in_swing (1: the paper's; at 0 the body keeps its speed into the
        # step, BENCHMARKS.md "Session 21") and, in the first step's swing, also by
        # vel_comp_in_first_swing ("Session 22")
        kv = self.k_vel_first_swing if self.n_steps == 1 else self.k_vel_swing
        f = np.array([*(self.k_com * (mid - com[:2]) - kv * v_body), 0.0])
        jac = self.chain[st].jacobian(d)
        t_leg, t_tr = self.chain[st].torques(d, f, jac=jac)
        t_w, _ = self.chain[st].torques(d, np.array([0.0, 0.0, self.weight]), trunk=False, jac=jac)
        tau[self.chain[st].leg_idx] += t_leg + t_w
        tau[self.chain[st].trunk_idx] += t_tr
        return x_sole

    def _send_gains(self, cmd: Command, state: int) -> None:
        """The gains of this state, sent when they change: the swing set on a swing leg,
        and before the first step the stance ankles' damping scaled by
        ankle_damping_before_step (ours; BENCHMARKS.md, session 9)."""
        sw = self.sm.swing if state not in (STANDING, FALLEN) else None
        gkey = (sw, self.sm.stepped)
        if gkey != self._gains_sent:
            kp, kd = self.kp_stance.copy(), self.kd_stance.copy()
            if sw is not None:
                kp[self.leg_idx[sw]] = self.kp_swing[self.leg_idx[sw]]
                kd[self.leg_idx[sw]] = self.kd_swing[self.leg_idx[sw]]
            if not self.sm.stepped:
                # before the first step the stance ankles may yield more to the push;
                # from the first step on, full damping
                for s_ in SIDES:
                    kd[self.leg_idx[s_][4:7]] *= self.p.ankle_damping_before_step
            cmd.kp, cmd.kd = kp, kd
            self._gains_sent = gkey
        else:
            cmd.kp = cmd.kd = None

    def _target_velocity(self, cmd: Command, target: np.ndarray, state: int, t: float) -> None:
        """Eq. 1's target velocity: the finite difference of the targets between ticks
        (zero on a change of state, when the targets jump), so the swing leg tracks its
        moving target without the lag of a pure PD."""
        if self._static_targets and state == self._prev_state == STANDING:
            self._target_vel[:] = 0.0  # cached double-stance targets: unchanged
        elif (
            self._prev_target is not None
            and state == self._prev_state
            and self._prev_t is not None
            and t > self._prev_t
        ):
            np.clip((target - self._prev_target) / (t - self._prev_t), -10.0, 10.0, out=self._target_vel)
        else:
            self._target_vel[:] = 0.0
        self._prev_target = target.copy()
        self._prev_state, self._prev_t = state, t
        cmd.target_vel = self._target_vel

    def _record_extras(self, bm: BalanceMeasures, state: int, x_sole: np.ndarray | None) -> None:
        """This tick's recorded readouts (:meth:`extras`): the balance measures, the step
        target, the swing sole's point and the kind of step under way."""
        ex = self._extras
        ex["ttbos_s"] = _finite(bm.ttbos)
        # the TtBoS the stepping decision acts on: +inf (99) while the re-step gate holds
        # (after a step, with the XCoM inside the support); while settling bm.ttbos is +inf
        gated = self.sm.state == STANDING and self.sm.gate_holds(bm.mos)
        ex["step_ttbos_s"] = 99.0 if gated else ex["ttbos_s"]
        ex["dtb_m"] = bm.dtb if math.isfinite(bm.dtb) else -99.0
        ex["mos_m"] = bm.mos if math.isfinite(bm.mos) else -99.0
        tgt = self.plan.target if (self.plan is not None and self.traj is not None) else (math.nan, math.nan)
        ex["step_target_x_m"], ex["step_target_y_m"] = tgt[0], tgt[1]
        if self.traj is not None and state not in (STANDING, FALLEN):
            ex["swing_x_m"], ex["swing_y_m"], ex["swing_z_m"] = x_sole.tolist()
        else:
            ex["swing_x_m"] = ex["swing_y_m"] = ex["swing_z_m"] = math.nan
        ex["step_kind"] = (
            float({"side": 1, "crossover": 2, "closing": 3}[self.step_kinds[-1]])
            if (self.step_kinds and state not in (STANDING, FALLEN))
            else 0.0
        )

    def _body_velocity(self, d, vel: np.ndarray, swing: str) -> np.ndarray:
        """(2,) horizontal CoM velocity of the body without the swing leg [m/s]:
        (M v - m_leg v_leg) / (M - m_leg), v_leg the swing leg's subtree CoM velocity."""
        thigh = self.thigh_body[swing]
        m_leg = self.leg_mass
        return (self.M * vel[:2] - m_leg * d.subtree_linvel[thigh][:2]) / (self.M - m_leg)

    def _hip_reaction(self, d, sw: str, st: str) -> np.ndarray:
        """Stance-hip torques (3,) that cancel the swing hip's reaction on the pelvis [N·m].

        The swing hip's torques tau_k about its world axes a_k push back on the pelvis
        with -sum tau_k a_k; the stance hip cancels it (as SIMBICON's stance-hip rule
        does), so swinging a leg does not pitch or roll the pelvis. The swing torques
        are those applied at the previous physics step.
        """
        jsw = self.hip_jnt[sw]
        jst = self.hip_jnt[st]
        torque_sw = d.actuator_force[self.leg_idx[sw][:3]]  # actuators follow DOFS order
        m = (d.xaxis[jsw].T @ torque_sw).tolist()  # (3,) swing hip torque on the thigh, world
        a0, a1, a2 = d.xaxis[jst].tolist()  # stance hip axes: solve x0 a0 + x1 a1 + x2 a2 = -m
        c12, c20, c01 = _cross(a1, a2), _cross(a2, a0), _cross(a0, a1)
        det = _dot(a0, c12)
        if abs(det) < 1e-9:  # pragma: no cover - gimbal lock of the hip hinges
            return np.zeros(3)
        return np.array([-_dot(m, c12) / det, -_dot(m, c20) / det, -_dot(m, c01) / det])

    # -- inverse kinematics of the stance leg(s) ---------------------------------------
    def _planted_ankle(self, d, side) -> np.ndarray:
        """Ankle position of a stance foot, flat on the floor where it was planted (3,) [m].

        Holding the planted point (not the current one) makes the leg pull a dragged foot
        back; a foot that has slid more than 3 cm anyway is re-planted where it is.
        """
        a = d.xpos[self.foot_body[side]].copy()
        p = self.planted_xy.get(side)
        if p is None or math.hypot(a[0] - p[0], a[1] - p[1]) > 0.03:
            if p is not None and self.sm.relocated():
                # Going beyond the paper: a foot the push has dragged 3 cm before any
                # step (an unplanned lift of the unloaded foot, "passive" in the summary)
                # leaves the body in a stance no step chose; from then on it is held as
                # after a step: the hold point with a_hold's CoM driving, the re-step
                # gate, the re-step lateral ratio, and the full velocity compensation and
                # ankle damping (vel_comp_before_step and ankle_damping_before_step end;
                # both 1 in the shipped set). Without that, on the PD targets alone, such
                # bodies crept at 2-6 cm/s in their narrow, staggered stance and stepped
                # backward seconds later (BENCHMARKS.md, session 18).
                self._ds_pel = None
                self._hold = None
            self.planted_xy[side] = p = a[:2].copy()
        a[:2] = p
        a[2] = -self.sole_local[2]
        return a

    def _stance_leg(self, side, pel_xy, d, target, reach, z_max=None) -> None:
        """Reverse IK: the stance foot stays planted, the pelvis goes to ``pel_xy``, upright,
        as high as the leg allows (nearly straight) but not above ``z_max``."""
        c, s_ = math.cos(self.yaw), math.sin(self.yaw)
        ankle = self._planted_ankle(d, side)
        ox, oy = self.hip_off[side][0] * c, self.hip_off[side][0] * s_  # Rz(yaw) (x_off, 0, 0)
        hx, hy = float(pel_xy[0]) + ox, float(pel_xy[1]) + oy
        rx, ry = float(ankle[0]) - hx, float(ankle[1]) - hy
        z = float(ankle[2]) + math.sqrt(max(reach**2 - (rx * rx + ry * ry), 0.25 * reach**2))
        if z_max is not None:
            z = min(z, z_max)
        # ankle - hip in the upright pelvis frame: Rz(yaw)^T (rx, ry, ankle_z - z)
        rel = (c * rx + s_ * ry, -s_ * rx + c * ry, float(ankle[2]) - z)
        # the grounded foot is held flat at the heading it was planted with (a target that
        # follows the foot's current heading lets it spin slowly under the leg's twist)
        sol = leg_ik(self.geom, rel, _rz(self.planted_yaw[side] - self.yaw), side)
        target[self.leg_idx[side]] = sol.as_array()

    def _double_stance(self, d, target, com, vel) -> np.ndarray:
        """Write the double-stance leg targets; return the CoM goal (2,) [m] they serve."""
        # The pelvis target slides toward the feet's midpoint (time constant tau_ds) rather
        # than jumping there at touch-down: a jump of 20 cm saturated the ankles, tipped
        # the feet and re-triggered steps. Once it has arrived, the targets depend only on
        # where the feet are planted and are recomputed only when a foot moves (1 mm).
        mid, self._hold = hold_point(
            d.xpos[self.foot_body["r"]],
            d.xpos[self.foot_body["l"]],
            com,
            vel,
            self.com_rel0,
            self.sm.stepped,
            self.p.ds_hold,
            self._hold,
            self._shift,
        )
        goal = mid + self.com_off0
        if self._ds_pel is None:
            self._ds_pel = d.xpos[self.pelvis][:2].copy()
        gap = goal - self._ds_pel
        if abs(float(gap[0])) > 1e-3 or abs(float(gap[1])) > 1e-3:
            self._ds_pel = self._ds_pel + gap * min(1.0, self.ctrl_dt / self.tau_ds)
            self._ds_key = None
            self._double_stance_solve(d, self._ds_pel, target)
            return mid
        self._ds_pel = goal
        key = [*d.xpos[self.foot_body["r"]][:2].tolist(), *d.xpos[self.foot_body["l"]][:2].tolist()]
        old = self._ds_key
        if old is not None and _max_abs_diff(key, old) < 1e-3:
            target[self._ds_idx] = self._ds_target
            self._static_targets = True
            return mid
        self._double_stance_solve(d, goal, target)
        self._ds_key = key
        self._ds_target = target[self._ds_idx].copy()
        return mid

    def _double_stance_solve(self, d, pel, target) -> None:
        # one pelvis height for both legs: the lower of the two legs' reach
        Rp = _rz(self.yaw)
        z = self.pelvis_z0
        for s in SIDES:
            ankle = self._planted_ankle(d, s)
            rel = ankle[:2] - (pel + (Rp @ self.hip_off[s])[:2])
            z = min(z, ankle[2] + math.sqrt(max(self.reach_double**2 - float(rel @ rel), 0.25 * self.reach_double**2)))
        for s in SIDES:
            self._stance_leg(s, pel, d, target, self.reach_double, z_max=z)
