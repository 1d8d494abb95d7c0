"""Motion export: BVH read back by an independent parser and forward kinematics, OpenSim MOT."""

from __future__ import annotations

import copy
import json
import math
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from conftest import run, run_cli
from pushrecovery.body.names import BODIES, ROOT_BODY
from pushrecovery.errors import PushRecoveryError
from pushrecovery.io import motion
from pushrecovery.io.motion import bvh_text, mot_text

#: a 90° push from behind that makes the default character step (1.5 s, 5 ms ticks)
SIM_DURATION, TICK = 1.5, 0.005
#: z-up (MuJoCo) to y-up (BVH), written out here again: x -> x, z -> y, y -> -z
C = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


@pytest.fixture(scope="module")
def push_run(character):
    r = run(sim_duration=SIM_DURATION, character=character, force=120.0, duration=0.4, angle=90.0, start=0.5)
    assert r.summary["outcome"] == "stepped" and r.recording.n == round(SIM_DURATION / TICK) + 1
    return r


@pytest.fixture(scope="module")
def bvh(push_run):
    rec = push_run.recording
    return parse_bvh(bvh_text(push_run.character.model, rec.time, rec.qpos))


def parse_bvh(text: str) -> dict:
    """The joints (name, parent index, offset, channels) in file order, the frame count,
    frame time and the (frames, channels) table of a BVH file."""
    tokens = text.split()
    joints: list[dict] = []
    stack: list[int] = []
    i = tokens.index("HIERARCHY") + 1
    end_site = False
    while tokens[i] != "MOTION":
        tok = tokens[i]
        if tok in ("ROOT", "JOINT"):
            joints.append({"name": tokens[i + 1], "parent": stack[-1] if stack else -1, "channels": []})
            i += 2
        elif tok == "End":
            assert tokens[i + 1] == "Site"
            end_site = True
            i += 2
        elif tok == "{":
            stack.append(-2 if end_site else len(joints) - 1)
            i += 1
        elif tok == "}":
            if stack.pop() == -2:
                end_site = False
            i += 1
        elif tok == "OFFSET":
            offset = np.array([float(v) for v in tokens[i + 1 : i + 4]])
            if stack[-1] == -2:
                joints[-1]["end"] = offset
            else:
                joints[-1]["offset"] = offset
            i += 4
        elif tok == "CHANNELS":
            n = int(tokens[i + 1])
            joints[-1]["channels"] = tokens[i + 2 : i + 2 + n]
            i += 2 + n
        else:
            raise AssertionError(f"unexpected token {tok!r}")
    assert tokens[i + 1] == "Frames:" and tokens[i + 3 : i + 5] == ["Frame", "Time:"]
    frames, frame_time = int(tokens[i + 2]), float(tokens[i + 5])
    n_channels = sum(len(j["channels"]) for j in joints)
    table = np.array([float(v) for v in tokens[i + 6 :]]).reshape(frames, n_channels)
    return {"joints": joints, "frames": frames, "frame_time": frame_time, "table": table}


def _axis_rotation(axis: str, deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return {
        "X": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
        "Y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
        "Z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
    }[axis]


def bvh_world(bvh: dict, frame: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Forward kinematics of one frame: each joint's (position, rotation) in the BVH's axes,
    the channels applied in the order the file lists them."""
    values = iter(bvh["table"][frame])
    out: list[tuple[np.ndarray, np.ndarray]] = []
    for j in bvh["joints"]:
        local_pos, local_rot = j["offset"].copy(), np.eye(3)
        for ch in j["channels"]:
            v = next(values)
            if ch.endswith("position"):
                local_pos["XYZ".index(ch[0])] += v
            else:
                local_rot = local_rot @ _axis_rotation(ch[0], v)
        if j["parent"] < 0:
            out.append((local_pos, local_rot))
        else:
            p, r = out[j["parent"]]
            out.append((p + r @ local_pos, r @ local_rot))
    return {j["name"]: pose for j, pose in zip(bvh["joints"], out, strict=True)}


def test_bvh_forward_kinematics_reproduces_mujoco_bodies(push_run, bvh):
    """Offsets and channels, read back and chained, put every body where MuJoCo has it
    (xpos, within 0.1 mm) and turn it as MuJoCo does (xmat, within 1e-6), over the whole
    step: frame i is tick 2 i (100 frames/s from 200 ticks/s)."""
    m = push_run.character.model
    d = mujoco.MjData(m)
    qpos = push_run.recording.qpos
    moved = 0.0
    for f in range(bvh["frames"]):
        d.qpos[:] = qpos[2 * f]
        mujoco.mj_kinematics(m, d)
        for name, (pos, rot) in bvh_world(bvh, f).items():
            b = m.body(name).id
            np.testing.assert_allclose(C.T @ pos, d.xpos[b], atol=1e-4, err_msg=f"{name}, frame {f}")
            np.testing.assert_allclose(C.T @ rot @ C, d.xmat[b].reshape(3, 3), atol=1e-6, err_msg=f"{name}, frame {f}")
        moved = max(moved, float(np.linalg.norm(d.xpos[m.body("foot_r").id] - d.xpos[m.body("foot_l").id])))
    assert moved > 0.3  # the frames hold a step, not only quiet standing


def test_bvh_hierarchy_and_frames(push_run, bvh):
    joints = bvh["joints"]
    assert len(joints) == len(BODIES) == 14
    assert {j["name"] for j in joints} == set(BODIES)
    assert joints[0]["name"] == ROOT_BODY and joints[0]["parent"] == -1
    assert joints[0]["channels"] == [
        *("Xposition", "Yposition", "Zposition"),
        *("Xrotation", "Zrotation", "Yrotation"),
    ]
    assert all(j["channels"] == ["Xrotation", "Zrotation", "Yrotation"] for j in joints[1:])
    np.testing.assert_array_equal(joints[0]["offset"], 0.0)
    leaves = {j["name"] for j in joints if "end" in j}
    assert leaves == {"head", "forearm_r", "forearm_l", "foot_r", "foot_l"}
    head = next(j for j in joints if j["name"] == "head")
    h = push_run.character.body.height
    standing = bvh_world(bvh, 0)
    assert (standing["head"][0] + head["end"])[1] == pytest.approx(h, abs=1e-3)  # the top of the head, y up
    # 200 ticks/s thinned to 100 frames/s: 1.5 s is 151 frames
    assert bvh["frame_time"] == pytest.approx(0.01, abs=1e-12)
    assert bvh["frames"] == 151
    # an explicit rate: the nearest tick to each frame time
    rec = push_run.recording
    at30 = parse_bvh(bvh_text(push_run.character.model, rec.time, rec.qpos, fps=30))
    assert at30["frames"] == 46 and at30["frame_time"] == pytest.approx(1 / 30, rel=1e-9)
    rows, fps = motion.bvh_frames(rec.time, 30)
    assert fps == 30 and rows[1] == 7 and rows[2] == 13  # 33.3 ms -> tick 7, 66.7 ms -> tick 13
    np.testing.assert_allclose(at30["table"][2], parse_row(push_run, 13), atol=1e-6)


def parse_row(push_run, tick: int) -> np.ndarray:
    """The BVH channels of one tick alone (a one-row motion)."""
    rec = push_run.recording
    return parse_bvh(bvh_text(push_run.character.model, rec.time[tick : tick + 1], rec.qpos[tick : tick + 1]))["table"][
        0
    ]


def test_bvh_channels_of_a_known_pose(character):
    """A knee bent by 30°, whose hinge turns about -x: the shank's X channel is -30, the
    others zero; the pelvis turned 40° to the left about the vertical: its Y channel is 40
    (MuJoCo's z is the BVH's y), and its position is the pelvis's, y up."""
    m = character.model
    q = character.qpos_stand.copy()
    q[m.jnt_qposadr[m.joint("knee_r_flex").id]] = math.radians(30)
    q[3:7] = [math.cos(math.radians(20)), 0.0, 0.0, math.sin(math.radians(20))]
    b = parse_bvh(bvh_text(m, [0.0], q[None]))
    names = [j["name"] for j in b["joints"]]
    row = b["table"][0]
    np.testing.assert_allclose(row[:3], C @ q[:3], atol=1e-6)
    np.testing.assert_allclose(row[3:6], [0.0, 0.0, 40.0], atol=1e-6)
    k = 6 + 3 * (names.index("shank_r") - 1)
    np.testing.assert_allclose(row[k : k + 3], [-30.0, 0.0, 0.0], atol=1e-6)
    others = np.delete(row[6:], range(k - 6, k - 3))
    np.testing.assert_allclose(others, 0.0, atol=1e-6)


def parse_mot(text: str) -> tuple[list[str], list[str], np.ndarray]:
    lines = text.splitlines()
    end = lines.index("endheader")
    names = lines[end + 1].split("\t")
    table = np.array([[float(v) for v in line.split("\t")] for line in lines[end + 2 :]], ndmin=2)
    return lines[:end], names, table


def test_mot_header_and_hinge_columns(push_run):
    m, rec = push_run.character.model, push_run.recording
    header, names, table = parse_mot(mot_text(m, rec.time, rec.qpos))
    assert header == ["Coordinates", "version=1", f"nRows={rec.n}", f"nColumns={len(names)}", "inDegrees=yes"]
    assert table.shape == (rec.n, len(names)) == (rec.n, 1 + 6 + 25)
    col = dict(zip(names, table.T, strict=True))
    assert names[:7] == ["time", *(f"pelvis_{s}" for s in ("tx", "ty", "tz", "tilt", "list", "rotation"))]
    np.testing.assert_allclose(col["time"], rec.time, atol=1e-12)
    hinges = [m.joint(j).name for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    assert sorted(names[7:]) == sorted(hinges) and len(hinges) == 25
    for name in hinges:
        want = np.degrees(rec.qpos[:, m.jnt_qposadr[m.joint(name).id]])
        np.testing.assert_allclose(col[name], want, rtol=1e-9, atol=1e-9, err_msg=name)
    # the root: position in OpenSim's ground axes (forward, up, right), and its rotation
    # Rx(tilt) Ry(list) Rz(rotation) in MuJoCo's axes (lateral, forward, vertical)
    np.testing.assert_allclose(col["pelvis_tx"], rec.qpos[:, 1], atol=1e-9)
    np.testing.assert_allclose(col["pelvis_ty"], rec.qpos[:, 2], atol=1e-9)
    np.testing.assert_allclose(col["pelvis_tz"], rec.qpos[:, 0], atol=1e-9)
    d = mujoco.MjData(m)
    for i in range(0, rec.n, 10):
        d.qpos[:] = rec.qpos[i]
        mujoco.mj_kinematics(m, d)
        tilt, lst, rot = col["pelvis_tilt"][i], col["pelvis_list"][i], col["pelvis_rotation"][i]
        composed = _axis_rotation("X", tilt) @ _axis_rotation("Y", lst) @ _axis_rotation("Z", rot)
        np.testing.assert_allclose(composed, d.xmat[m.body(ROOT_BODY).id].reshape(3, 3), atol=1e-8)


def test_mot_shows_a_known_joint_angle(character):
    m = character.model
    q = character.qpos_stand.copy()
    q[m.jnt_qposadr[m.joint("hip_l_flex").id]] = math.radians(35)
    q[3:7] = [math.cos(math.radians(10)), 0.0, 0.0, math.sin(math.radians(10))]  # 20° to the left
    _, names, table = parse_mot(mot_text(m, [0.0, 0.005], np.stack([character.qpos_stand, q])))
    col = dict(zip(names, table[1], strict=True))
    assert col["hip_l_flex"] == pytest.approx(35.0, abs=1e-9)
    assert col["pelvis_rotation"] == pytest.approx(20.0, abs=1e-9)
    assert col["pelvis_tilt"] == pytest.approx(0.0, abs=1e-9) and col["pelvis_list"] == pytest.approx(0.0, abs=1e-9)
    assert all(v == 0.0 for n, v in col.items() if n not in ("time", "hip_l_flex", "pelvis_rotation", "pelvis_ty"))


def test_rows_of_a_diverged_run_are_left_out_and_bad_shapes_refused(character):
    m = character.model
    q = np.stack([character.qpos_stand] * 3)
    q[2, 5] = np.nan
    _, _, table = parse_mot(mot_text(m, [0.0, 0.005, 0.01], q))
    assert table.shape[0] == 2
    assert parse_bvh(bvh_text(m, [0.0, 0.005, 0.01], q))["frames"] == 1
    with pytest.raises(PushRecoveryError, match=r"shape \(n, nq\) = \(2, 32\)"):
        mot_text(m, [0.0, 0.005], q)
    with pytest.raises(PushRecoveryError, match="increase strictly"):
        bvh_text(m, [0.0, 0.0, 0.01], q)


def test_a_hinge_off_its_body_origin_refuses_the_bvh_but_not_the_mot(character):
    """A BVH's OFFSETs are fixed joint centres, so a hinge anchored away from its body's
    origin cannot be written as one; the MOT holds joint angles only and is written."""
    m = copy.copy(character.model)
    knee = m.joint("knee_l_flex").id
    m.jnt_pos[knee] = [0.0, 0.0, 0.01]
    q = np.stack([character.qpos_stand] * 2)
    q[1, m.jnt_qposadr[knee]] = math.radians(20)
    _, names, table = parse_mot(mot_text(m, [0.0, 0.005], q))
    assert dict(zip(names, table[1], strict=True))["knee_l_flex"] == pytest.approx(20.0, abs=1e-9)
    with pytest.raises(PushRecoveryError, match=r"BVH export needs every hinge at its body's origin"):
        bvh_text(m, [0.0, 0.005], q)


def _simulate_cli(out):
    return run_cli(
        ["simulate", "--force", "120", "--duration", "0.4", "--start", "0.5", "--sim-duration", "1"]
        + ["--no-video", "--no-plots", "--quiet", "--out", out]
    )


def test_simulate_writes_the_motion_files_and_a_failure_leaves_neither(tmp_path, monkeypatch):
    out = tmp_path / "run"
    rc, _, err = _simulate_cli(out)
    assert rc == 0, err
    b = parse_bvh((out / "motion.bvh").read_text())
    assert b["frames"] == 101 and len(b["joints"]) == 14
    header, _, table = parse_mot((out / "motion.mot").read_text())
    assert header[2] == "nRows=201" and table.shape[0] == 201
    assert {"motion.bvh", "motion.mot"} <= set(json.loads((out / ".pushrecovery").read_text())["files"])

    def full_disk(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(motion, "write_mot", full_disk)  # after motion.bvh was written
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    rc, _, err = _simulate_cli(out)
    assert rc == 2 and err.count("\n") == 1 and "No space left on device" in err, err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # the earlier run, whole
    fresh = tmp_path / "fresh"
    rc, _, err = _simulate_cli(fresh)
    assert rc == 2 and not fresh.exists(), err


def test_a_run_folder_is_exported_again_from_its_trajectory_and_model(tmp_path):
    """The README's recipe: a run folder's ``model.xml`` and ``trajectory.csv`` (its
    ``qpos_*`` columns) give the same BVH as the run wrote, and another frame rate."""
    from pushrecovery.io.trajectory import read_trajectory

    out = tmp_path / "run"
    rc, _, err = _simulate_cli(out)
    assert rc == 0, err
    cols = read_trajectory(out / "trajectory.csv")
    model = mujoco.MjModel.from_xml_path(str(out / "model.xml"))
    qpos = np.column_stack([cols[f"qpos_{i}"] for i in range(model.nq)])
    again = parse_bvh(bvh_text(model, cols["time_s"], qpos))
    written = parse_bvh((out / "motion.bvh").read_text())
    assert [(j["name"], j["channels"]) for j in again["joints"]] == [
        (j["name"], j["channels"]) for j in written["joints"]
    ]
    assert np.allclose([j["offset"] for j in again["joints"]], [j["offset"] for j in written["joints"]])
    assert again["frames"] == written["frames"]
    assert np.allclose(again["table"], written["table"], atol=1e-4)  # the CSV's 10 digits
    # the README's block itself, on this run folder
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    (block,) = [b for b in re.findall(r"```python\n(.*?)```", readme, re.S) if "motion_30fps.bvh" in b]
    exec(block.replace("runs/demo", str(out)), {})
    slow = parse_bvh((out / "motion_30fps.bvh").read_text())
    assert slow["frames"] == 31 and slow["frame_time"] == pytest.approx(1 / 30)
