"""Offscreen video of a recorded run (MuJoCo renderer, EGL or OSMesa; MP4 via ffmpeg).

Frames are rendered from the recorded ``qpos`` with ``mj_forward``, never from a live
simulation. The camera follows the CoM horizontally; the push is drawn as a red arrow
pointing at its point of application, its length proportional to the force (0.15 m +
0.5 m per 100 N, at most 0.6 H). The swing path drawn ahead of the foot is the recorded
sequence of swing targets to the end of the present swing: hindsight, with the target
re-evaluations of the swing's first 70 % in it.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import mujoco
import numpy as np

from pushrecovery.errors import PushRecoveryError
from pushrecovery.push.push import direction_vector


def frame_times(duration: float, fps: float) -> np.ndarray:
    """Times of the video frames [s]: 0, 1/fps, ... up to ``duration``."""
    n = int(np.floor(duration * fps + 1e-9)) + 1
    return np.arange(n) / fps


def _arrow(scene: mujoco.MjvScene, start: np.ndarray, end: np.ndarray, width: float, rgba) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.zeros(9), np.asarray(rgba, np.float32)
    )
    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, width, start, end)
    # MuJoCo (4.0.1) draws an arrow at half the length mjv_connector gives it (measured in
    # an empty scene: a 1 m connector was drawn 0.5 m long): the tip must reach ``end``
    g.size[2] *= 2.0
    scene.ngeom += 1


def render_frames(
    character,
    rec,
    *,
    push=None,
    fps: float = 30.0,
    width: int = 640,
    height: int = 480,
    progress: bool = False,
    decorate=None,
):
    """Yield RGB frames (height, width, 3) uint8 of the recorded run, each captioned with
    its time, the locomotion state and the push force (:func:`caption`).

    ``decorate(scene, data, k)`` may add geoms for tick k (used by later overlays); with
    it, the frame also carries the legend of :func:`balance_overlay`'s marks.
    """
    m = character.model
    d = mujoco.MjData(m)
    try:
        with warnings.catch_warnings():  # a GL backend that cannot start warns before it fails
            warnings.simplefilter("ignore")
            renderer = mujoco.Renderer(m, height, width)
    except Exception as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]  # one line
        raise PushRecoveryError(
            f"offscreen rendering failed ({first}); install Mesa (make sysdeps) and use MUJOCO_GL=egl or osmesa"
            ", or leave the video out (--no-video)"
        ) from None
    try:
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        H = character.body.height
        cam.distance = 1.9 * H
        cam.azimuth = camera_azimuth(None if push is None else push.angle)
        cam.elevation = -10.0
        times = frame_times(rec.time[-1], fps)
        dt = rec.dt or 1.0
        it = range(len(times))
        if progress:
            from tqdm import tqdm

            it = tqdm(it, desc="rendering", unit="frame")
        look = rec.com[0].copy()
        for i in it:
            k = min(int(round(times[i] / dt)), rec.n - 1)
            d.qpos[:] = rec.qpos[k]
            d.qvel[:] = rec.qvel[k]
            mujoco.mj_forward(m, d)
            look[:2] = rec.com[k, :2]
            look[2] = 0.55 * H
            cam.lookat[:] = look
            renderer.update_scene(d, cam)
            f = rec.push_force[k]
            fn = float(np.linalg.norm(f))
            if push is not None and fn > 1e-6:
                b = push.body
                p = d.xpos[b] + d.xmat[b].reshape(3, 3) @ push.local_point
                length = min(0.15 + 0.5 * fn / 100.0, 0.6 * H)  # capped: in frame up to any force
                _arrow(renderer.scene, p - length * f / fn, p, 0.03, (0.9, 0.1, 0.1, 1.0))
            if decorate is not None:
                decorate(renderer.scene, d, k)
            yield caption(renderer.render(), float(rec.time[k]), int(rec.state[k]), fn, legend=decorate is not None)
    finally:
        renderer.close()


def camera_azimuth(push_angle: float | None) -> float:
    """The free camera's azimuth [deg] for a push from ``push_angle`` (None: no push).

    The camera looks across the push, 20 deg off square toward the character's front (it
    faces +y; for a push from the front too), so that the push arrow and the steps along
    it are seen side-on; a push from behind is filmed from the front-right. Without a
    push: from the front-right
    (235 deg). MuJoCo's azimuth a looks along (cos a, sin a); the push drives the body
    along the direction of :func:`~pushrecovery.push.push.direction_vector`.
    """
    if push_angle is None:
        return 235.0
    phi = math.degrees(math.atan2(*direction_vector(push_angle)[1::-1]))  # the push's heading
    # of the views across the push, 20 deg off square either way, the one most from the
    # front of the body (sin a most negative; first on a tie)
    views = (phi + 110.0, phi - 110.0, phi + 70.0, phi - 70.0)
    return min(views, key=lambda a: round(math.sin(math.radians(a)), 9)) % 360.0


def _line(scene, a, b, width: float, rgba) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.zeros(9), np.asarray(rgba, np.float32)
    )
    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, width, np.asarray(a, float), np.asarray(b, float))
    scene.ngeom += 1


def _dot(scene, p, radius: float, rgba) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        g,
        mujoco.mjtGeom.mjGEOM_SPHERE,
        np.array([radius, 0, 0]),
        np.asarray(p, float),
        np.eye(3).ravel(),
        np.asarray(rgba, np.float32),
    )
    scene.ngeom += 1


#: the legend of :func:`balance_overlay`'s marks, as drawn under each frame
OVERLAY_LEGEND = "green: support   white: CoM   orange: XCoM   blue: foot target, swing path   red: push"


def caption(frame: np.ndarray, t: float, state: int, push_n: float, legend: bool = False) -> np.ndarray:
    """``frame`` (h, w, 3) uint8 with its time [s], locomotion state and push force [N]
    written at the top left, on a dark band (and :data:`OVERLAY_LEGEND` at the bottom)."""
    from PIL import Image, ImageDraw

    from pushrecovery.control.base import STATE_NAMES

    img = Image.fromarray(np.ascontiguousarray(frame))
    draw = ImageDraw.Draw(img)
    text = f"t = {t:5.2f} s   {STATE_NAMES.get(state, str(state)).replace('_', ' ')}"
    if push_n > 1e-6:
        text += f"   push {push_n:.0f} N"
    lines = [(4, text)] + ([(img.height - 16, OVERLAY_LEGEND)] if legend else [])
    for y, line in lines:
        x0, y0, x1, y1 = draw.textbbox((6, y), line)
        draw.rectangle((x0 - 3, y0 - 2, x1 + 3, y1 + 2), fill=(20, 20, 20))
        draw.text((6, y), line, fill=(255, 255, 255))
    return np.asarray(img)


def balance_overlay(character, rec):
    """A ``decorate`` callback drawing, from recorded state only: the base of support
    (soles on the floor, green outline), the CoM (white) and XCoM (orange) projections,
    the foot target (blue disc) and the planned swing path (blue dots)."""
    from pushrecovery.balance.support import convex_hull

    m = character.model
    fg = [m.geom(f"foot_{s}_geom").id for s in ("r", "l")]
    sx, sy, sz = m.geom_size[fg[0]]
    corners = np.array([[x, y, -sz] for x in (-sx, sx) for y in (-sy, sy)])
    ex = rec.extras
    z = 0.003

    def decorate(scene, d, k):
        pts = [
            d.geom_xpos[g][None, :2] + (corners @ d.geom_xmat[g].reshape(3, 3).T)[:, :2]
            for f, g in enumerate(fg)
            if rec.foot_contact[k, f]
        ]
        if pts:
            hull = convex_hull(np.concatenate(pts))
            for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True):
                _line(scene, [a[0], a[1], z], [b[0], b[1], z], 0.012, (0.1, 0.8, 0.2, 1.0))
        _dot(scene, [rec.com[k, 0], rec.com[k, 1], z], 0.035, (1.0, 1.0, 1.0, 1.0))
        _dot(scene, [rec.xcom[k, 0], rec.xcom[k, 1], z], 0.035, (1.0, 0.55, 0.0, 1.0))
        _line(
            scene, [rec.com[k, 0], rec.com[k, 1], z], [rec.xcom[k, 0], rec.xcom[k, 1], z], 0.008, (1.0, 0.55, 0.0, 1.0)
        )
        tx = ex["step_target_x_m"][k] if "step_target_x_m" in ex else np.nan
        if np.isfinite(tx):
            _dot(scene, [tx, ex["step_target_y_m"][k], z], 0.045, (0.2, 0.4, 1.0, 0.8))
            # the swing path from here on: the recorded desired swing positions
            j = k
            # (to the end of this swing: a re-step at touch-down goes on without a gap)
            while j < rec.n and np.isfinite(ex["swing_x_m"][j]) and j < k + 200 and rec.state[j] == rec.state[k]:
                if (j - k) % 4 == 0:
                    _dot(
                        scene,
                        [ex["swing_x_m"][j], ex["swing_y_m"][j], max(ex["swing_z_m"][j], 0.0) + z],
                        0.014,
                        (0.2, 0.4, 1.0, 0.9),
                    )
                j += 1

    return decorate


def render_video(
    character,
    rec,
    path: Path,
    *,
    push=None,
    fps: float = 30.0,
    width: int = 640,
    height: int = 480,
    progress: bool = False,
    decorate=None,
) -> int:
    """Write an H.264 MP4 of the run to ``path``; return the number of frames."""
    import imageio_ffmpeg

    frames = render_frames(
        character, rec, push=push, fps=fps, width=width, height=height, progress=progress, decorate=decorate
    )
    # the first frame before the writer starts: a renderer that cannot start is then the
    # one error, not followed by ffmpeg's complaint about a video without frames
    first = next(frames, None)
    if first is None:
        raise PushRecoveryError("the run has no frame to render")
    try:  # from here the renderer is open: closed whatever happens
        return _encode(imageio_ffmpeg, frames, first, path, fps, width, height)
    finally:
        frames.close()


def _encode(imageio_ffmpeg, frames, first, path: Path, fps: float, width: int, height: int) -> int:
    """Send ``first`` and the rest of ``frames`` to an H.264 MP4 at ``path``; frame count."""
    writer = imageio_ffmpeg.write_frames(
        str(path),
        (width, height),
        fps=fps,
        codec="libx264",
        pix_fmt_out="yuv420p",
        macro_block_size=16,
        output_params=["-crf", "23"],
        ffmpeg_log_level="error",
    )
    writer.send(None)
    n = 0
    try:
        writer.send(np.ascontiguousarray(first))
        n = 1
        for frame in frames:
            writer.send(np.ascontiguousarray(frame))
            n += 1
    finally:
        writer.close()
    return n
