"""The simulated top-down RGB-D camera: renders RGB and metric depth headless (EGL) on request.

The camera runs at ``rate_hz`` in sim time: the World calls :meth:`SimCamera.on_step` every tick, and at
each frame slot the camera stores the scene's state (positions only: a copy of qpos/mocap, a few
microseconds). Rendering happens only when a consumer calls :meth:`SimCamera.capture`, from the stored
state of the slot ``latency_frames`` before the current one, in a separate MjData; the noise model
(depth noise growing with z^2, missing pixels, RGB noise) then draws from a generator of the frame's own,
seeded from the World's seed and the frame's slot (and size): a frame is the same whoever asks for it,
when, and in which order.

The renderers live on a thread of their own (an OpenGL context is current in one thread), with their own
copy of the model: a frame renders and is noised there while the simulation goes on, and the consumer
waits only for what is not done yet. A consumer that knows when it will ask (the presence monitor, at its
rate) has its frame rendered ahead (:meth:`SimCamera.prefetch_depth`). As each frame's noise depends on
its slot alone, the run is the same as with rendering in line.
"""

from __future__ import annotations

import copy
import math
import queue
import threading
import time
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor

import mujoco
import numpy as np

from cobot_fill.config.models import CameraConfig
from cobot_fill.perception.camera import CameraModel, RGBDFrame
from cobot_fill.sim.exceptions import SimError
from cobot_fill.sim.scene import CAMERA_NAME

#: Cameras the collector found unclosed (:meth:`SimCamera.__del__`), their renderers still to free.
_COLLECTED: queue.SimpleQueue = queue.SimpleQueue()


def _close_collected() -> None:
    """Close the cameras the collector found unclosed, outside the collector (where a pool's locks are free)."""
    while True:
        try:
            camera = _COLLECTED.get_nowait()
        except queue.Empty:
            return
        camera.close(wait=False)

#: A stored scene: (slot, qpos, mocap_pos, mocap_quat).
Snapshot = tuple[int, np.ndarray, np.ndarray, np.ndarray]


class SimCamera:
    """Renders frames of the camera ``name`` of a World's model."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, config: CameraConfig, *, noise_seed: int = 0,
                 name: str = CAMERA_NAME, noise_stream: int = 0, faults=None) -> None:
        """``noise_seed``: the seed of every frame's noise (a frame's draws come from it and the frame's slot:
        rendering a frame's RGB — only when read: the conveyor's marker, Alg. 2's items, a recording — or
        not, ahead or in line, changes no draw of the run); ``noise_stream``: a second camera's own draws (its
        spawn keys start with ``100 + noise_stream``; stream 0 keeps the keys below)."""
        self.model = model
        self.data = data
        self.config = config
        self.noise_seed = noise_seed
        self.faults = faults
        """The frames' injected faults (:class:`~cobot_fill.sim.faults.CameraFaults`; None: none)."""
        self._key_prefix: tuple[int, ...] = () if noise_stream == 0 else (100 + noise_stream,)
        self.camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
        if self.camera_id < 0:
            raise SimError(f"no camera named {name!r}")
        self.name = name
        self.period_s = 1.0 / config.rate_hz
        # The render thread's own model and data: its kinematics switch island sleeping off, which must
        # never reach the physics' model. Static bodies the World moves are copied into it per frame.
        self._render_model = copy.copy(model)
        self._render_model.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)  # static bodies posed too
        self._render_data = mujoco.MjData(self._render_model)
        self._pool: ThreadPoolExecutor | None = None
        self._render_thread: int | None = None
        self._renderer: mujoco.Renderer | None = None  # RGB, multisampled (render thread only)
        self._depth_renderers: dict[tuple[int, int], mujoco.Renderer] = {}  # (width, height): depth, one sample
        self._snapshots: deque[Snapshot] = deque(maxlen=config.noise.latency_frames + 2)
        self._cache: tuple[int, RGBDFrame, bool] | None = None  # (slot, frame, with RGB)
        self.renders = 0
        """Frames rendered so far (a render is the expensive part)."""
        self.render_time_s = 0.0
        """Wall time the simulation spent on frames (waiting for renders, noising), summed [s]."""
        self._depth_models: dict[tuple[int, int], CameraModel] = {}  # low-resolution depth frames' intrinsics
        self._depth_cache: tuple[tuple[int, int, int], RGBDFrame] | None = None
        self._ahead: dict[tuple[int, int, int], Future] = {}  # (slot, width, height) -> its depth, rendering
        self._wanted: list[tuple[int, int, int]] = []  # to render ahead once the slot's scene is stored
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
        """Poses of everything to render, static bodies included (the render model sleeps no island)."""
        mujoco.mj_kinematics(self._render_model, data)
        mujoco.mj_camlight(self._render_model, data)

    def _slot(self, time_s: float) -> int:
        return int(math.floor(time_s / self.period_s + 1e-9))

    def reset(self) -> None:
        """Forget stored states and frames (the World was reset)."""
        self._snapshots.clear()
        self._cache = None
        self._depth_cache = None
        self._ahead.clear()
        self._wanted.clear()
        self._next_slot_time = -1.0
        self.on_step()

    def on_step(self) -> None:
        """Store the state at a frame slot boundary (called by the World after every physics step)."""
        if self.data.time < self._next_slot_time:
            return
        slot = self._slot(self.data.time)
        self._next_slot_time = (slot + 1) * self.period_s - 1e-9
        self._snapshots.append((slot, self.data.qpos.copy(), self.data.mocap_pos.copy(), self.data.mocap_quat.copy()))
        if self._wanted:
            wanted, self._wanted = self._wanted, []
            for key in wanted:
                if key[0] <= slot:
                    self._render_ahead(key)
                else:
                    self._wanted.append(key)

    # ----- frames -----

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
        start = time.perf_counter()
        snapshot, statics = self._snapshot(slot), self._statics()
        size = (self.config.width_px, self.config.height_px)
        # Both passes go to the render thread at once, the depth first (each noised there); asked for its RGB
        # after its depth, the frame keeps that depth.
        depth_job = None
        if cached is None:
            depth_job = self._ahead.pop((slot, *size), None)
            self._drop_stale(slot)
            if depth_job is None:
                depth_job = self._submit(self._draw_depth, snapshot, statics, size, slot)
        color_job = self._submit(self._draw_rgb, snapshot, statics) if rgb else None
        depth = cached[1].depth if depth_job is None else depth_job.result()[0]
        color = color_job.result() if color_job is not None else np.zeros((size[1], size[0], 3), dtype=np.uint8)
        self.render_time_s += time.perf_counter() - start
        frame = RGBDFrame(color, depth, snapshot[0] * self.period_s, self.camera_model)
        if self.faults is not None:
            frame = self.faults.deliver(slot, frame)
        self._cache = (slot, frame, rgb)
        self.renders += 1
        return frame

    def rgb_for(self, frame: RGBDFrame) -> Future:
        """The noised RGB of a frame :meth:`capture` delivered (within the last ``latency_frames`` + 1 frame
        periods), as a Future: its own RGB if it was rendered with it, else rendered now on the render thread
        while the simulation goes on (for a viewer: a recording shows every look's RGB, the task reads a
        few). It is the RGB :meth:`capture` would have rendered, noise included."""
        slot = int(round(frame.time_s / self.period_s))
        cached = self._cache
        if cached is not None and cached[1] is frame and cached[2]:
            done: Future = Future()
            done.set_result(frame.rgb)
            return done
        snapshot = self._snapshot(slot)
        if snapshot[0] != slot:
            raise SimError(f"the scene of the frame at {frame.time_s:.3f} s is no longer stored")
        return self._submit(self._draw_rgb, snapshot, self._statics())

    def capture_depth(self, width_px: int, height_px: int) -> RGBDFrame:
        """A depth-only frame of the same stream at a lower resolution (the presence monitor's), with the
        same latency and depth noise; its RGB is black. Much cheaper than :meth:`capture`."""
        slot = self._slot(self.data.time) - self.config.noise.latency_frames
        key = (slot, width_px, height_px)
        if self._depth_cache is not None and self._depth_cache[0] == key:
            return self._depth_cache[1]
        model = self._depth_model(width_px, height_px)
        start = time.perf_counter()
        job = self._ahead.pop(key, None)
        self._drop_stale(slot)
        if job is None:
            job = self._submit(self._draw_depth, self._snapshot(slot), self._statics(), (width_px, height_px), slot)
        depth, time_s = job.result()
        self.depth_render_time_s += time.perf_counter() - start
        self.depth_renders += 1
        frame = RGBDFrame(np.zeros((height_px, width_px, 3), dtype=np.uint8), depth, time_s, model)
        if self.faults is not None:
            frame = self.faults.deliver(slot, frame)
        self._depth_cache = (key, frame)
        return frame

    def prefetch_depth(self, width_px: int, height_px: int, at_s: float) -> None:
        """Have the depth of the frame delivered at sim time ``at_s`` rendered ahead, on the render thread, as
        soon as its scene is stored: :meth:`capture_depth`'s at a low resolution, :meth:`capture`'s at the
        camera's own (a guess that turns out wrong only costs a render)."""
        self._depth_model(width_px, height_px)
        key = (self._slot(at_s) - self.config.noise.latency_frames, width_px, height_px)
        if key in self._ahead or key in self._wanted:
            return
        if self._snapshots and key[0] <= self._snapshots[-1][0]:
            self._render_ahead(key)
        else:
            self._wanted.append(key)

    def _drop_stale(self, slot: int) -> None:
        """Forget what was rendered ahead for slots before ``slot`` (a look that came later, or never)."""
        for stale in [k for k in self._ahead if k[0] < slot]:
            del self._ahead[stale]

    def _render_ahead(self, key: tuple[int, int, int]) -> None:
        slot, width_px, height_px = key
        self._ahead[key] = self._submit(self._draw_depth, self._snapshot(slot), self._statics(),
                                        (width_px, height_px), slot)

    def _depth_model(self, width_px: int, height_px: int) -> CameraModel:
        model = self._depth_models.get((width_px, height_px))
        if model is None:
            if width_px > self.model.vis.global_.offwidth or height_px > self.model.vis.global_.offheight:
                raise SimError(f"depth frames of {width_px} x {height_px} exceed the offscreen buffer")
            model = self._depth_models[width_px, height_px] = CameraModel.from_fovy(
                float(self.model.cam_fovy[self.camera_id]), width_px, height_px, self.camera_model.camera_in_robot)
        return model

    def _snapshot(self, slot: int) -> Snapshot:
        """The stored state of ``slot`` (or the newest before it)."""
        return next((s for s in reversed(self._snapshots) if s[0] <= slot), self._snapshots[0])

    def _statics(self) -> tuple[np.ndarray, np.ndarray]:
        """The poses of the bodies fixed to the world now (the World may move one: the conveyor)."""
        return self.model.body_pos.copy(), self.model.body_quat.copy()

    # ----- the render thread -----

    def _submit(self, function, *args) -> Future:
        _close_collected()
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"{self.name}_render")
            self._render_thread = self._pool.submit(threading.get_ident).result()
        return self._pool.submit(function, *args)

    def in_render_thread(self, function, *args):
        """``function(*args)`` run on the render thread (where the renderers' GL contexts are current), and
        its result."""
        return self._submit(function, *args).result()

    def _restore(self, snapshot: Snapshot, statics: tuple[np.ndarray, np.ndarray]) -> mujoco.MjData:
        """The render data set to a stored state (render thread)."""
        _, qpos, mocap_pos, mocap_quat = snapshot
        model, rd = self._render_model, self._render_data
        model.body_pos[:], model.body_quat[:] = statics
        rd.qpos[:] = qpos
        rd.mocap_pos[:] = mocap_pos
        rd.mocap_quat[:] = mocap_quat
        rd.time = snapshot[0] * self.period_s
        self._kinematics(rd)
        return rd

    def _draw_depth(self, snapshot: Snapshot, statics, size: tuple[int, int], slot: int) -> tuple[np.ndarray, float]:
        """(noised metric depth [m], the frame's time) of a stored state at ``size`` (width, height), the
        frame of ``slot`` (render thread)."""
        rd = self._restore(snapshot, statics)
        renderer = self._depth_renderer(*size)
        renderer.update_scene(rd, self.camera_id)
        return self._depth_noise(renderer.render().astype(np.float32), slot), float(rd.time)

    def _draw_rgb(self, snapshot: Snapshot, statics) -> np.ndarray:
        """The noised RGB of a stored state (render thread)."""
        rd = self._restore(snapshot, statics)
        renderer = self._full_renderer()
        renderer.update_scene(rd, self.camera_id)
        return self._rgb_noise(renderer.render(), snapshot[0])

    def _new_renderer(self, height_px: int, width_px: int, *, multisample: bool = True) -> mujoco.Renderer:
        """A renderer of the render model (render thread); ``multisample`` False: one sample a pixel (the
        context's sample count is read from the model when it is made)."""
        quality = self._render_model.vis.quality
        samples = quality.offsamples
        if not multisample:
            quality.offsamples = 0
        try:
            return mujoco.Renderer(self._render_model, height_px, width_px)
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
        (``tests/test_perception.py``), at twice the cost."""
        renderer = self._depth_renderers.get((width_px, height_px))
        if renderer is None:
            renderer = self._new_renderer(height_px, width_px, multisample=False)
            renderer.enable_depth_rendering()
            self._depth_renderers[width_px, height_px] = renderer
        return renderer

    # ----- noise -----

    def _depth_noise(self, depth: np.ndarray, slot: int) -> np.ndarray:
        """Depth noise growing with z^2 and missing pixels (when the noise model is on), drawn for the frame
        ``slot`` at this size from the noise seed (SeedSequence spawn key (2, slot, width, height)), in
        single precision like the depth."""
        noise = self.config.noise
        if not noise.enabled:
            return depth
        height, width = depth.shape
        key = (*self._key_prefix, 2, max(slot, 0), width, height)
        rng = np.random.default_rng(np.random.SeedSequence(self.noise_seed, spawn_key=key))
        if noise.depth_std_at_1m_m > 0:
            scale = rng.standard_normal(depth.shape, dtype=np.float32)
            scale *= np.float32(noise.depth_std_at_1m_m)
            scale *= depth
            scale *= depth
            depth = depth + scale
        if noise.missing_fraction > 0:
            depth[rng.random(depth.shape, dtype=np.float32) < noise.missing_fraction] = 0.0
        return depth

    def _rgb_noise(self, rgb: np.ndarray, slot: int) -> np.ndarray:
        """Gaussian noise on every channel (when the noise model is on), drawn for the frame ``slot`` from
        the noise seed (SeedSequence spawn key (1, slot))."""
        noise = self.config.noise
        if not noise.enabled or noise.rgb_std <= 0:
            return rgb
        key = (*self._key_prefix, 1, max(slot, 0))
        rng = np.random.default_rng(np.random.SeedSequence(self.noise_seed, spawn_key=key))
        noisy = rng.standard_normal(rgb.shape, dtype=np.float32)  # single precision: a quarter of the cost
        noisy *= np.float32(noise.rgb_std)
        noisy += rgb  # in place: no more frame-sized arrays
        return np.clip(noisy, 0, 255, out=noisy).astype(np.uint8)

    def close(self, *, wait: bool = True) -> None:
        """Free the renderers (on the render thread, where their contexts are current) and the thread; the
        next frame starts both anew. ``wait`` False: leave both to the render thread (the collector's
        call, which must not block: it may run while any thread holds any lock)."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        self._ahead.clear()
        self._wanted.clear()
        if threading.get_ident() == self._render_thread:  # collected on the render thread itself
            self._close_renderers()
            pool.shutdown(wait=False)
            return
        job = pool.submit(self._close_renderers)
        if wait:
            job.result()
        pool.shutdown(wait=wait)

    def __del__(self) -> None:
        # A World dropped without close(): its GL contexts are freed where they are current, by the render
        # thread, at the next frame any camera asks for (_close_collected). Nothing here may take a lock: the
        # collector runs this wherever an allocation triggers it, and a wait there deadlocks (seen when a test
        # session's last collection found a World nobody closed), as does a submit to a pool there (the
        # collection ran inside another camera's ThreadPoolExecutor.submit, which holds the executors' global
        # lock while it starts its thread). SimpleQueue.put is safe here (the queue keeps the camera alive).
        if self._pool is not None:
            _COLLECTED.put(self)

    def _close_renderers(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        for renderer in self._depth_renderers.values():
            renderer.close()
        self._depth_renderers.clear()
