"""The simulated top-down RGB-D camera: renders RGB and metric depth headless (EGL) on request.

The camera runs at ``rate_hz`` in sim time: the World calls :meth:`SimCamera.on_step` every tick, and at
each frame slot the camera stores the scene's state (positions only: a copy of qpos/mocap, a few
microseconds). Rendering happens only when a consumer calls :meth:`SimCamera.capture`, from the stored
state of the slot ``latency_frames`` before the current one, in a separate MjData; the noise model
(depth noise growing with z^2, missing pixels, RGB noise) then draws from the World's seeded generator.
"""

from __future__ import annotations

import math
import time
from collections import deque

import mujoco
import numpy as np

from cobot_fill.config.models import CameraConfig
from cobot_fill.perception.camera import CameraModel, RGBDFrame
from cobot_fill.sim.exceptions import SimError
from cobot_fill.sim.scene import CAMERA_NAME


class SimCamera:
    """Renders frames of the camera ``name`` of a World's model."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, config: CameraConfig, rng: np.random.Generator,
                 *, rgb_seed: int = 0, name: str = CAMERA_NAME) -> None:
        """``rng``: the depth noise's draws; ``rgb_seed``: the RGB noise's (each frame's from the seed and its
        slot: the same whoever asks for the RGB and when, so that rendering it — only when read: the
        conveyor's marker, Alg. 2's items, a recording — or not changes no draw of the run)."""
        self.model = model
        self.data = data
        self.config = config
        self.rng = rng
        self.rgb_seed = rgb_seed
        self.camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
        if self.camera_id < 0:
            raise SimError(f"no camera named {name!r}")
        self.name = name
        self.period_s = 1.0 / config.rate_hz
        self._render_data = mujoco.MjData(model)
        self._renderer: mujoco.Renderer | None = None  # RGB, multisampled
        self._depth_renderers: dict[tuple[int, int], mujoco.Renderer] = {}  # (width, height): depth, one sample
        self._snapshots: deque[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = deque(
            maxlen=config.noise.latency_frames + 2)
        self._cache: tuple[int, RGBDFrame, bool] | None = None  # (slot, frame, with RGB)
        self.renders = 0
        """Frames rendered so far (a render is the expensive part)."""
        self.render_time_s = 0.0
        """Wall time spent rendering and noising frames, summed [s] (for the benchmarks)."""
        self._depth_models: dict[tuple[int, int], CameraModel] = {}  # low-resolution depth frames' intrinsics
        self._depth_cache: tuple[tuple[int, int, int], RGBDFrame] | None = None
        self.depth_renders = 0
        """Low-resolution depth frames rendered (:meth:`capture_depth`)."""
        self.depth_render_time_s = 0.0
        self.camera_model = self._camera_model()
        """Intrinsics from fovy and resolution, extrinsics T_C^R from the (fixed) camera's pose."""
        self.reset()

    def _camera_model(self) -> CameraModel:
        rd = self._render_data
        rd.qpos[:] = self.data.qpos
        self._kinematics(rd)
        cam_to_robot = np.eye(4)
        cam_to_robot[:3, :3] = rd.cam_xmat[self.camera_id].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
        cam_to_robot[:3, 3] = rd.cam_xpos[self.camera_id]
        c = self.config
        return CameraModel.from_fovy(float(self.model.cam_fovy[self.camera_id]), c.width_px, c.height_px, cam_to_robot)

    def _kinematics(self, data: mujoco.MjData) -> None:
        """Poses of everything to render, static bodies included (island sleeping would skip them)."""
        model = self.model
        flags = model.opt.enableflags
        model.opt.enableflags = flags & ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        try:
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)
        finally:
            model.opt.enableflags = flags

    def _slot(self, time_s: float) -> int:
        return int(math.floor(time_s / self.period_s + 1e-9))

    def reset(self) -> None:
        """Forget stored states and frames (the World was reset)."""
        self._snapshots.clear()
        self._cache = None
        self._depth_cache = None
        self._next_slot_time = -1.0
        self.on_step()

    def on_step(self) -> None:
        """Store the state at a frame slot boundary (called by the World after every physics step)."""
        if self.data.time < self._next_slot_time:
            return
        slot = self._slot(self.data.time)
        self._next_slot_time = (slot + 1) * self.period_s - 1e-9
        self._snapshots.append((slot, self.data.qpos.copy(), self.data.mocap_pos.copy(), self.data.mocap_quat.copy()))

    def capture(self, *, rgb: bool = True) -> RGBDFrame:
        """The frame delivered now: the scene of ``latency_frames`` slots ago, rendered and noised.

        ``rgb`` False: the depth image alone (its RGB black), for a consumer that reads only depth (the
        occupancy grid, the box's detection); the RGB pass and its noise are two thirds of a frame's cost.
        Asking again within the same frame period returns the same frame without rendering (a frame with
        RGB serves a request for depth).
        """
        slot = self._slot(self.data.time) - self.config.noise.latency_frames
        cached = self._cache if self._cache is not None and self._cache[0] == slot else None
        if cached is not None and (cached[2] or not rgb):
            return cached[1]
        rd = self._restore(slot)
        start = time.perf_counter()
        # A slot's depth is rendered and noised once: asked for its RGB after its depth, the frame gets
        # the same depth, so the depth noise's draws never depend on who asked for RGB.
        depth = cached[1].depth if cached is not None else self._depth_noise(self._render_depth(rd))
        if rgb:
            color = self._rgb_noise(self._render_rgb(rd), slot)
        else:
            color = np.zeros((self.config.height_px, self.config.width_px, 3), dtype=np.uint8)
        self.render_time_s += time.perf_counter() - start
        frame = RGBDFrame(color, depth, float(rd.time), self.camera_model)
        self._cache = (slot, frame, rgb)
        self.renders += 1
        return frame

    def _restore(self, slot: int) -> mujoco.MjData:
        """The render data set to the stored state of ``slot`` (or the newest before it)."""
        snapshot = next((s for s in reversed(self._snapshots) if s[0] <= slot), self._snapshots[0])
        _, qpos, mocap_pos, mocap_quat = snapshot
        rd = self._render_data
        rd.qpos[:] = qpos
        rd.mocap_pos[:] = mocap_pos
        rd.mocap_quat[:] = mocap_quat
        rd.time = snapshot[0] * self.period_s
        self._kinematics(rd)
        return rd

    def capture_depth(self, width_px: int, height_px: int) -> RGBDFrame:
        """A depth-only frame of the same stream at a lower resolution (the presence monitor's), with the
        same latency and depth noise; its RGB is black. Much cheaper than :meth:`capture`."""
        slot = self._slot(self.data.time) - self.config.noise.latency_frames
        key = (slot, width_px, height_px)
        if self._depth_cache is not None and self._depth_cache[0] == key:
            return self._depth_cache[1]
        if (width_px, height_px) not in self._depth_models:
            if width_px > self.model.vis.global_.offwidth or height_px > self.model.vis.global_.offheight:
                raise SimError(f"depth frames of {width_px} x {height_px} exceed the offscreen buffer")
            self._depth_models[width_px, height_px] = CameraModel.from_fovy(
                float(self.model.cam_fovy[self.camera_id]), width_px, height_px, self.camera_model.camera_in_robot)
        renderer, model = self._depth_renderer(width_px, height_px), self._depth_models[width_px, height_px]
        rd = self._restore(slot)
        start = time.perf_counter()
        renderer.update_scene(rd, self.camera_id)
        depth = self._depth_noise(renderer.render().astype(np.float32))
        self.depth_render_time_s += time.perf_counter() - start
        self.depth_renders += 1
        frame = RGBDFrame(np.zeros((height_px, width_px, 3), dtype=np.uint8), depth, float(rd.time), model)
        self._depth_cache = (key, frame)
        return frame

    def _new_renderer(self, height_px: int, width_px: int, *, multisample: bool = True) -> mujoco.Renderer:
        """A renderer of the model; ``multisample`` False: one sample a pixel (the context's sample count is
        read from the model when it is made)."""
        quality = self.model.vis.quality
        samples = quality.offsamples
        if not multisample:
            quality.offsamples = 0
        try:
            return mujoco.Renderer(self.model, height_px, width_px)
        except mujoco.FatalError as error:
            raise SimError(
                f"cannot create an OpenGL context for rendering ({error}); without a display, set "
                "MUJOCO_GL=egl before mujoco is imported (importing cobot_fill first does it)") from error
        finally:
            quality.offsamples = samples

    def _full_renderer(self) -> mujoco.Renderer:
        """The RGB renderer: multisampled, as a sensor integrates over each pixel (anti-aliased edges)."""
        if self._renderer is None:
            self._renderer = self._new_renderer(self.config.height_px, self.config.width_px)
        return self._renderer

    def _depth_renderer(self, width_px: int, height_px: int) -> mujoco.Renderer:
        """A depth renderer, one sample a pixel: the depth read back from a multisampled buffer is the same
        (``tests/test_camera.py``), at twice the cost."""
        renderer = self._depth_renderers.get((width_px, height_px))
        if renderer is None:
            renderer = self._new_renderer(height_px, width_px, multisample=False)
            renderer.enable_depth_rendering()
            self._depth_renderers[width_px, height_px] = renderer
        return renderer

    def _render_depth(self, data: mujoco.MjData) -> np.ndarray:
        """Metric depth at the camera's resolution [m]."""
        renderer = self._depth_renderer(self.config.width_px, self.config.height_px)
        renderer.update_scene(data, self.camera_id)
        return renderer.render().astype(np.float32)

    def _render_rgb(self, data: mujoco.MjData) -> np.ndarray:
        renderer = self._full_renderer()
        renderer.update_scene(data, self.camera_id)
        return renderer.render().copy()

    def _depth_noise(self, depth: np.ndarray) -> np.ndarray:
        """Depth noise growing with z^2 and missing pixels (when the noise model is on)."""
        noise = self.config.noise
        if not noise.enabled:
            return depth
        rng = self.rng
        if noise.depth_std_at_1m_m > 0:
            depth = depth + (noise.depth_std_at_1m_m * depth * depth * rng.standard_normal(depth.shape)).astype(
                np.float32)
        if noise.missing_fraction > 0:
            depth = np.where(rng.random(depth.shape) < noise.missing_fraction, np.float32(0.0), depth)
        return depth.astype(np.float32)

    def _rgb_noise(self, rgb: np.ndarray, slot: int) -> np.ndarray:
        """Gaussian noise on every channel (when the noise model is on), drawn for the frame ``slot`` from
        the RGB seed (SeedSequence spawn key (1, slot))."""
        noise = self.config.noise
        if not noise.enabled or noise.rgb_std <= 0:
            return rgb
        rng = np.random.default_rng(np.random.SeedSequence(self.rgb_seed, spawn_key=(1, max(slot, 0))))
        noisy = rng.normal(0.0, noise.rgb_std, rgb.shape)
        noisy += rgb  # in place: the same sums as rgb + noise, without two more frame-sized arrays
        return np.clip(noisy, 0, 255, out=noisy).astype(np.uint8)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        for renderer in self._depth_renderers.values():
            renderer.close()
        self._depth_renderers.clear()
