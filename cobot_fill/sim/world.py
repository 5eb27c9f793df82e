"""The simulated cell: build from config, reset from a seed, step at exactly 1 kHz, ground truth.

Ground-truth accessors (poses of items, box, TCP; contact forces) serve tests and the metrics report
only; the controller and perception never read them.
"""

from __future__ import annotations

import time
import weakref
from collections.abc import Callable

import mujoco
import numpy as np
from numpy.typing import NDArray

from cobot_fill import franka
from cobot_fill.config.models import ScenarioConfig
from cobot_fill.sim import items as items_mod
from cobot_fill.sim import scene as scene_mod
from cobot_fill.sim.camera import SimCamera
from cobot_fill.sim.conveyor import Conveyor
from cobot_fill.sim.exceptions import SimError
from cobot_fill.sim.faults import Faults, marker_box_px
from cobot_fill.sim.gripper import Gripper
from cobot_fill.sim.human import HumanAgent
from cobot_fill.sim.item_contacts import HeldItemContacts
from cobot_fill.sim.names import MARKER_GEOM, SAFETY_CAMERA_NAME
from cobot_fill.sim.robot import PandaInterface

TIMESTEP_S = 0.001

#: The worlds whose camera has not been closed (:meth:`World.close_all`).
_OPEN: weakref.WeakSet = weakref.WeakSet()


def forward_all(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """``mj_forward`` with island sleeping off for the call, so that static and sleeping bodies' poses
    are recomputed too (after their model poses or qpos were set directly)."""
    flags = model.opt.enableflags
    model.opt.enableflags = flags & ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    try:
        mujoco.mj_forward(model, data)
    finally:
        model.opt.enableflags = flags




class World:
    """MuJoCo model and data of the work cell, with the robot and gripper interfaces.

    ``World(config)`` builds the cell from ``config.scene`` and resets it with ``config.seed``.
    """

    def __init__(self, config: ScenarioConfig, *, seed: int | None = None,
                 customize: Callable[[mujoco.MjSpec], None] | None = None) -> None:
        """``customize`` may add to the cell's MjSpec before it is compiled (e.g. a test's obstacle)."""
        self.config = config
        self.spec = scene_mod.build_scene_spec(config.scene, config.human, config.seed)
        if customize is not None:
            customize(self.spec)
        self.model = self.spec.compile()
        if abs(self.model.opt.timestep - TIMESTEP_S) > 1e-12:
            raise SimError(f"the model's timestep is {self.model.opt.timestep} s; the cell runs at exactly 1 kHz")
        self.data = mujoco.MjData(self.model)
        self.robot = PandaInterface(self.model, self.data,
                                    torque_rate_limit_nm_per_s=config.controller.torque_rate_limit_nm_per_s)
        self.gripper = Gripper(self.model, self.data)
        self.conveyor = Conveyor(self.model, self.data, config.scene, seed=config.seed)
        self.human: HumanAgent | None = None
        """The scripted co-worker (``human.enabled``)."""
        self._arm_qpos = self.robot._qpos_idx
        self._finger_qpos = self.gripper._qpos
        self.rng = np.random.default_rng(config.seed if seed is None else seed)
        self.camera: SimCamera | None = None
        self.safety_camera: SimCamera | None = None
        """The depth camera over the whole cell (``scene.safety_camera.enabled``), for the separation monitor."""
        self.physics_time_s = 0.0
        """Wall time spent in mj_step, summed [s] (for the benchmarks)."""
        self.human_time_s = 0.0
        """Wall time spent on the simulated co-worker (his script and hand's servo before each mj_step, what
        he feels after it), summed [s]."""
        self.reset(seed)
        if config.human.enabled:
            self.human = HumanAgent(self.model, self.data, config, self.rng)
            forward_all(self.model, self.data)
        self.faults = Faults(config.faults, self._seed)
        """The injected faults (``[faults]``) and the log of those that happened (ground truth)."""
        self.conveyor.faults = self.faults.belt()
        marker = self.model.geom(MARKER_GEOM).id
        top = config.scene.camera
        faults = self.faults.camera(1.0 / top.rate_hz, top.width_px,
                                    lambda frame: marker_box_px(self.model, self.data, marker, frame))
        self.camera = SimCamera(self.model, self.data, top, noise_seed=self._seed, faults=faults)
        contacts = HeldItemContacts(self.model, self.data, self.item_names())
        index_of = {self.model.body(name).id: k for k, name in enumerate(self.item_names())}
        self.faults.attach(self, lambda: index_of.get(contacts.pinched_item()))
        if config.scene.safety_camera.enabled:
            self.safety_camera = SimCamera(self.model, self.data, config.scene.safety_camera, noise_seed=self._seed,
                                           name=SAFETY_CAMERA_NAME, noise_stream=1)
        _OPEN.add(self)

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    @property
    def cameras(self) -> list[SimCamera]:
        """The cameras made so far: the top-down one, and the safety camera when there is one."""
        return [camera for camera in (self.camera, self.safety_camera) if camera is not None]

    @property
    def timestep_s(self) -> float:
        return float(self.model.opt.timestep)

    def reset(self, seed: int | None = None) -> None:
        """Back to the configured initial state; ``seed`` (default: the config's) seeds ``self.rng`` (the
        human's draws) and the camera's noise (drawn per frame from the seed and the frame's slot:
        :class:`~cobot_fill.sim.camera.SimCamera`)."""
        seed = self.config.seed if seed is None else seed
        self.rng = np.random.default_rng(seed)
        self._seed = seed
        for camera in self.cameras:
            camera.noise_seed = seed
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._arm_qpos] = self.config.robot.initial_q_rad
        width = self.config.robot.initial_finger_width_m
        self.data.qpos[self._finger_qpos] = 0.5 * width
        self.gripper.reset(width)
        self.conveyor.reset()
        if self.human is not None:
            self.human.rng = self.rng
            self.human.reset()
        mujoco.mj_forward(self.model, self.data)
        # Power-up with brakes released: the arm starts holding itself against gravity (a real Panda's
        # gravity compensation); from here the controller's torque ramps under the rate limit.
        self.robot.reset(self.data.qfrc_bias[self.robot._dof_idx])
        mujoco.mj_forward(self.model, self.data)
        for camera in self.cameras:
            camera.reset()

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics ticks of 1 ms (the hand's servo runs every tick)."""
        dt = self.model.opt.timestep
        human = self.human
        faults = self.faults if self.faults.stepping else None
        for _ in range(n):
            if faults is not None:
                faults.step(float(self.data.time))
            self.gripper.apply()
            self.conveyor.step(dt)
            start = time.perf_counter()
            if human is not None:
                human.step(float(self.data.time), dt)
                stepped = time.perf_counter()
                self.human_time_s += stepped - start
                start = stepped
            mujoco.mj_step(self.model, self.data)
            stepped = time.perf_counter()
            self.physics_time_s += stepped - start
            if human is not None:
                human.measure_contacts()
                self.human_time_s += time.perf_counter() - stepped
            self.camera.on_step()
            if self.safety_camera is not None:
                self.safety_camera.on_step()

    def close(self) -> None:
        """Free the camera's renderers (their GL contexts and buffers: about 90 MB a scenario run that
        Python's collector does not give back). The world can still step; a new frame renders anew."""
        for camera in self.cameras:
            camera.close()
        _OPEN.discard(self)

    @staticmethod
    def close_all() -> int:
        """Close every world not closed yet (a test session after each test: a world left to the collector
        has its GL contexts freed wherever the collection happens to run, not on their render thread);
        how many there were."""
        worlds = list(_OPEN)
        for world in worlds:
            world.close()
        return len(worlds)

    # ----- ground truth (tests and metrics only) -----

    def site_pose(self, name: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(position [m], 3x3 rotation) of a site in R."""
        site = self.model.site(name)
        return self.data.site_xpos[site.id].copy(), self.data.site_xmat[site.id].reshape(3, 3).copy()

    def body_pose(self, name: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(position [m], 3x3 rotation) of a body frame in R."""
        body = self.model.body(name)
        return self.data.xpos[body.id].copy(), self.data.xmat[body.id].reshape(3, 3).copy()

    def tcp_pose(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return self.site_pose("tcp")

    def set_free_body_pose(self, name: str, position, quat=(1.0, 0.0, 0.0, 0.0)) -> None:
        """Put a free body (an item, the box) at a pose in R, at rest — for setting up scenes and
        experiments, not during a run (it is a teleport)."""
        body = self.model.body(name)
        joint = body.jntadr[0]
        if joint < 0 or self.model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE:
            raise SimError(f"{name!r} is not a free body")
        qpos, dof = self.model.jnt_qposadr[joint], self.model.jnt_dofadr[joint]
        self.data.qpos[qpos:qpos + 7] = [*position, *quat]
        self.data.qvel[dof:dof + 6] = 0.0
        forward_all(self.model, self.data)

    def move_static_body(self, name: str, position, quat=(1.0, 0.0, 0.0, 0.0)) -> None:
        """Relocate a body welded to the world (the conveyor) — scene set-up, not physics."""
        body = self.model.body(name)
        if body.jntnum[0] != 0 or body.mocapid[0] >= 0:
            raise SimError(f"{name!r} is not a static body")
        self.model.body_pos[body.id] = position
        self.model.body_quat[body.id] = quat
        forward_all(self.model, self.data)

    def item_names(self) -> list[str]:
        """Every item: the conveyor's, those in the box at the start, the human's supply."""
        return [f"{items_mod.ITEM_PREFIX}{k}" for k in range(sum(items_mod.item_counts(self.config.scene,
                                                                                         self.config.human)))]

    def item_poses(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(positions (n, 3) [m], rotations (n, 3, 3)) of every item (:meth:`item_names`' order) in R, at once."""
        ids = getattr(self, "_item_ids", None)
        if ids is None:
            ids = self._item_ids = np.array([self.model.body(name).id for name in self.item_names()], dtype=int)
        return self.data.xpos[ids].copy(), self.data.xmat[ids].reshape(-1, 3, 3).copy()

    def arm_constraint_torque(self) -> NDArray[np.float64]:
        """MuJoCo's constraint forces on the 7 arm joints [N m] (contacts and limits): the test oracle of
        the external-torque observer."""
        return self.data.qfrc_constraint[self.robot._dof_idx].copy()

    def joint_limit_margin(self) -> float:
        """Smallest distance of an arm joint to its limit now [rad]."""
        q = self.data.qpos[self._arm_qpos]
        return float(min((q - franka.Q_MIN).min(), (franka.Q_MAX - q).min()))
