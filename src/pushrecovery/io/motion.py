"""The simulated motion in the formats of animation and of biomechanics: BVH and OpenSim MOT.

Both are written from recorded generalized coordinates (``qpos``, one row per control
tick) of the compiled character, never from a live simulation; a row whose ``qpos`` is
not finite (the last of a diverged run) is left out.

**BVH** (:func:`bvh_text`, :func:`write_bvh`), for Blender, Maya or MotionBuilder:

* the HIERARCHY is the model's body tree: the root body (``pelvis``) is the ROOT, every
  other body a JOINT named by its body, and a body without children ends in an
  ``End Site`` at the end of its geom's longest axis away from the body origin (the hand,
  the toes, the top of the head). OFFSET is the body's position in its parent's frame
  in the rest pose (MuJoCo's ``body_pos``; the joint centre, where the hinges act); the
  ROOT's OFFSET is zero and its position channels are its world position, so that
  readers that add the OFFSET and readers that take the channels as absolute agree;
* axes: **y up**. MuJoCo's world is z up, the character facing +y with +x on its
  right; BVH tools expect y up, so every vector is written as ``C v`` and every rotation
  as ``C R Cᵀ``, with ``C`` the rotation x → x, z → y, y → −z (the character faces −z, +x
  stays its right);
* units: **metres** (the model's; Blender's importer has a scale option) and **degrees**;
* channels: ROOT ``Xposition Yposition Zposition Xrotation Zrotation Yrotation``, every
  JOINT ``Xrotation Zrotation Yrotation``: the rotation relative to the parent body is
  ``Rx(a) · Rz(b) · Ry(c)`` with the angles in the order the channels are listed
  (intrinsic, about the child's own axes, the usual BVH reading). In MuJoCo's axes that
  is flexion about x, then about −y, then about z: the order in which the model composes
  the hinges of a 3-DoF joint (:mod:`pushrecovery.body.joints`), so the channels of a
  hip, ankle, shoulder or the waist are its hinge angles, up to the axes' signs. A body
  with one hinge (knee, elbow) or none (thorax, head) gets the same three channels, as
  BVH does. Angles are unwrapped over time (continuous, so they may leave ±180°);
* MOTION: ``Frames`` and ``Frame Time`` [s]. A frame is the recorded tick nearest its
  time (no interpolation); by default every k-th tick, k the smallest whole number that
  brings the tick rate to at most :data:`MAX_BVH_FPS` (100 Hz for the 5 ms control
  period), so the frames are ticks exactly.

**MOT** (:func:`mot_text`, :func:`write_mot`), an OpenSim ``Storage`` file (tab-separated
columns, the header ``Coordinates`` / ``version=1`` / ``nRows=`` / ``nColumns=`` (time
included) / ``inDegrees=yes`` / ``endheader``) that OpenSim's ``Storage`` and
``TimeSeriesTable`` and any TSV reader read: one row per recorded tick, ``time`` [s], the
root's six coordinates and then each hinge by its joint name [deg] (``hip_r_flex``, …;
:mod:`pushrecovery.body.joints` gives their signs). The root's coordinates follow
OpenSim's pelvis: ``<root>_tx, _ty, _tz`` its position [m] in OpenSim's ground axes
(X forward = the model's +y, Y up = +z, Z right = +x) and ``<root>_tilt, _list,
_rotation`` [deg] the free joint's quaternion as intrinsic rotations about the lateral
(the model's x), forward (y) and vertical (z) axes, in that order (OpenSim's pelvis
order, Z-X-Y of its own axes), right-handed. The names are this model's, not those of
an OpenSim model (gait2392's ``hip_flexion_r`` is our ``hip_r_flex``, with its own
signs and joint centres): map the columns before driving an OpenSim model with them.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from pushrecovery.errors import PushRecoveryError, check_range, check_real

#: largest default BVH frame rate [frames/s]; a faster recording is thinned to a whole
#: fraction of its tick rate (see :func:`bvh_frames`)
MAX_BVH_FPS = 120.0
#: y-up axes of BVH from MuJoCo's z-up world: x -> x, z -> y, y -> -z (a proper rotation)
Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
#: BVH rotation channels, in the order they are listed and composed (intrinsic)
BVH_ROTATION = ("Xrotation", "Zrotation", "Yrotation")
BVH_POSITION = ("Xposition", "Yposition", "Zposition")
#: OpenSim's ground axes (X forward, Y up, Z right) from MuJoCo's world axes: (y, z, x)
OPENSIM_AXES = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
#: suffixes of the root's six MOT columns (translation [m], then rotation [deg])
MOT_ROOT = ("tx", "ty", "tz", "tilt", "list", "rotation")


def euler_degrees(mats: np.ndarray, order: str) -> np.ndarray:
    """(n, 3) intrinsic Euler angles [deg] of the rotation matrices ``mats`` (n, 3, 3),
    ``R = R_order[0](a) · R_order[1](b) · R_order[2](c)`` (``order`` such as ``"XZY"``),
    unwrapped over the n rows so that each angle changes continuously. At gimbal lock
    (the middle angle at ±90°) the last angle is set to zero: the rotation stays exact."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Gimbal lock", category=UserWarning)
        ang = Rotation.from_matrix(mats).as_euler(order)  # (n, 3) [rad]
    return np.degrees(np.unwrap(ang, axis=0))


def _check_motion(model: mujoco.MjModel, times, qpos) -> tuple[np.ndarray, np.ndarray]:
    """``times`` (n,) [s] and ``qpos`` (n, nq) as float arrays without the rows whose
    ``qpos`` is not finite (the end of a diverged run), or the one-line error."""
    t = np.asarray(times, float)
    q = np.asarray(qpos, float)
    if t.ndim != 1 or t.size == 0:
        raise PushRecoveryError(f"motion times must be a non-empty 1-d array [s], got shape {t.shape}")
    if q.shape != (t.size, model.nq):
        raise PushRecoveryError(
            f"motion qpos must have shape (n, nq) = ({t.size}, {model.nq}) for {t.size} times, got {q.shape}"
        )
    if not np.isfinite(t).all() or (np.diff(t) <= 0).any():
        raise PushRecoveryError("motion times must be finite and increase strictly")
    finite = np.isfinite(q).all(axis=1)
    if not finite.any():
        raise PushRecoveryError("motion qpos: no row is finite (a diverged run)")
    return t[finite], q[finite]


def bvh_frames(times: np.ndarray, fps: float | None = None) -> tuple[np.ndarray, float]:
    """Rows of the recording that become BVH frames, and the frame rate [frames/s].

    ``fps`` None: every k-th row, k the smallest whole number with ``rate / k <=``
    :data:`MAX_BVH_FPS` (``rate`` the recording's, from its first two ``times`` [s]; a
    single row is one frame at that rate). Else frames at ``times[0] + i / fps`` up to
    the last time, each the row nearest it (ties to the earlier row).
    """
    n = len(times)
    if fps is None:
        if n < 2:
            return np.zeros(1, int), MAX_BVH_FPS
        rate = 1.0 / float(times[1] - times[0])
        k = max(1, math.ceil(rate / MAX_BVH_FPS - 1e-9))
        return np.arange(0, n, k), rate / k
    fps = check_range("BVH frame rate", check_real("BVH frame rate", fps), 0.0, None, unit="frames/s", lo_open=True)
    span = float(times[-1] - times[0])
    want = times[0] + np.arange(int(math.floor(span * fps + 1e-9)) + 1) / fps
    if n == 1:
        return np.zeros(len(want), int), fps
    right = np.clip(np.searchsorted(times, want), 1, n - 1)
    left = right - 1
    nearest = np.where(want - times[left] <= times[right] - want, left, right)
    return nearest, fps


def _children(model: mujoco.MjModel) -> dict[int, list[int]]:
    kids: dict[int, list[int]] = {b: [] for b in range(model.nbody)}
    for b in range(1, model.nbody):
        kids[int(model.body_parentid[b])].append(b)
    return kids


def _root_body(model: mujoco.MjModel, kids: dict[int, list[int]]) -> int:
    """The one body on the world, which carries the model's only free joint."""
    top = kids[0]
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    if len(top) != 1 or len(free) != 1 or model.jnt_bodyid[free[0]] != top[0]:
        raise PushRecoveryError(
            f"motion export needs one body on the world with the model's only free joint; this model has "
            f"{len(top)} bodies on the world and {len(free)} free joints"
        )
    return top[0]


def _end_site(model: mujoco.MjModel, body: int) -> np.ndarray:
    """(3,) end of a leaf body in its frame [m]: of the ends of its geoms' longest
    bounding-box axes, the one farthest from the body origin (zero without geoms)."""
    best = np.zeros(3)
    for g in range(model.body_geomadr[body], model.body_geomadr[body] + model.body_geomnum[body]):
        centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        k = int(np.argmax(half))
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, model.geom_quat[g])
        for sign in (1.0, -1.0):
            p = model.geom_pos[g] + rot.reshape(3, 3) @ (centre + sign * half[k] * np.eye(3)[k])
            if np.linalg.norm(p) > np.linalg.norm(best):
                best = p
    return best


def _check_joint_types(model: mujoco.MjModel) -> None:
    other = set(model.jnt_type.tolist()) - {int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_FREE)}
    if other:
        raise PushRecoveryError("motion export handles a free root joint and hinges only, not slide or ball joints")


def _check_joint_centres(model: mujoco.MjModel) -> None:
    # a hinge whose anchor is not the body origin moves the origin itself: the BVH's fixed
    # OFFSETs (joint centres) would then not hold (the MOT's joint angles do not care)
    _check_joint_types(model)
    hinge = model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE
    if np.abs(model.jnt_pos[hinge]).max(initial=0.0) > 0:
        raise PushRecoveryError(
            "BVH export needs every hinge at its body's origin (jnt_pos = 0); the MOT export does not"
        )


def _fmt(values) -> str:
    return " ".join(f"{v:.6f}" for v in values)


def bvh_text(model: mujoco.MjModel, times, qpos, fps: float | None = None) -> str:
    """The BVH file (text) of the motion ``qpos`` (n, nq) at ``times`` (n,) [s] of
    ``model``, the compiled character; ``fps``: frame rate [frames/s], None for the
    default of :func:`bvh_frames`. Conventions: the module's docstring (y up, metres,
    degrees, ``Xrotation Zrotation Yrotation``)."""
    t, q = _check_motion(model, times, qpos)
    _check_joint_centres(model)
    kids = _children(model)
    root = _root_body(model, kids)
    order: list[int] = []  # bodies depth first: the order of the MOTION columns
    lines = ["HIERARCHY"]

    def add(b: int, depth: int) -> None:
        pad = "\t" * depth
        order.append(b)
        name = model.body(b).name
        if b == root:
            lines.extend([f"ROOT {name}", "{", f"\tOFFSET {_fmt(np.zeros(3))}"])
            lines.append(f"\tCHANNELS 6 {' '.join(BVH_POSITION + BVH_ROTATION)}")
        else:
            lines.extend([f"{pad}JOINT {name}", f"{pad}{{", f"{pad}\tOFFSET {_fmt(Y_UP @ model.body_pos[b])}"])
            lines.append(f"{pad}\tCHANNELS 3 {' '.join(BVH_ROTATION)}")
        for c in kids[b]:
            add(c, depth + 1)
        if not kids[b]:
            end = Y_UP @ _end_site(model, b)
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{", f"{pad}\t\tOFFSET {_fmt(end)}", f"{pad}\t}}"])
        lines.append(f"{pad}}}")

    add(root, 0)
    rows, rate = bvh_frames(t, fps)
    d = mujoco.MjData(model)
    world = np.empty((len(rows), model.nbody, 3, 3))  # (frames, nbody, 3, 3) body rotations, y up
    root_pos = np.empty((len(rows), 3))
    for i, r in enumerate(rows):
        d.qpos[:] = q[r]
        mujoco.mj_kinematics(model, d)
        world[i] = Y_UP @ d.xmat.reshape(-1, 3, 3) @ Y_UP.T
        root_pos[i] = Y_UP @ d.xpos[root]
    euler = "".join(c[0] for c in BVH_ROTATION)
    columns = [root_pos]
    for b in order:
        parent = int(model.body_parentid[b])
        local = world[:, b] if b == root else np.swapaxes(world[:, parent], 1, 2) @ world[:, b]
        columns.append(euler_degrees(local, euler))
    table = np.hstack(columns)  # (frames, 3 + 3 nbody)
    lines += ["MOTION", f"Frames: {len(rows)}", f"Frame Time: {1.0 / rate:.10g}"]
    lines += [_fmt(row) for row in table]
    return "\n".join(lines) + "\n"


def mot_columns(model: mujoco.MjModel, times, qpos) -> dict[str, np.ndarray]:
    """The MOT table as named columns: ``time`` [s], the root's six coordinates ([m],
    OpenSim's ground axes; [deg]) and each hinge [deg] by its joint name, in model order
    (see the module's docstring)."""
    t, q = _check_motion(model, times, qpos)
    _check_joint_types(model)
    root = _root_body(model, _children(model))
    a = model.jnt_qposadr[model.body_jntadr[root]]  # the root's free joint (_root_body)
    name = model.body(root).name
    pos = q[:, a : a + 3] @ OPENSIM_AXES.T  # (n, 3) [m]
    # MuJoCo's quaternion is (w, x, y, z), scipy's (x, y, z, w) (its scalar_first needs scipy 1.14)
    rot = Rotation.from_quat(q[:, [a + 4, a + 5, a + 6, a + 3]]).as_matrix()
    ang = euler_degrees(rot, "XYZ")  # lateral, forward, vertical: OpenSim's pelvis tilt, list, rotation
    cols = {"time": t}
    for i, suffix in enumerate(MOT_ROOT):
        cols[f"{name}_{suffix}"] = pos[:, i] if i < 3 else ang[:, i - 3]
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            cols[model.joint(j).name] = np.degrees(q[:, model.jnt_qposadr[j]])
    return cols


def mot_text(model: mujoco.MjModel, times, qpos) -> str:
    """The OpenSim MOT file (text) of the motion ``qpos`` (n, nq) at ``times`` (n,) [s]:
    the header, then :func:`mot_columns` tab-separated, one row per time."""
    cols = mot_columns(model, times, qpos)
    table = np.column_stack(list(cols.values())) + 0.0  # (n, ncols); + 0.0: no "-0" in the file
    head = ["Coordinates", "version=1", f"nRows={table.shape[0]}", f"nColumns={table.shape[1]}", "inDegrees=yes"]
    body = ["\t".join(f"{v:.10g}" for v in row) for row in table]
    return "\n".join([*head, "endheader", "\t".join(cols), *body]) + "\n"


def write_bvh(model: mujoco.MjModel, times, qpos, path: str | Path, fps: float | None = None) -> None:
    """Write :func:`bvh_text` to ``path``."""
    Path(path).write_text(bvh_text(model, times, qpos, fps))


def write_mot(model: mujoco.MjModel, times, qpos, path: str | Path) -> None:
    """Write :func:`mot_text` to ``path``."""
    Path(path).write_text(mot_text(model, times, qpos))
