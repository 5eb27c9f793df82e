"""Wire a :class:`~cobot_fill.viz.RunRecorder` to a running task: what is logged, from where, how often.

Every ``viz.decimation_ticks`` ticks a row of the Fig. 9 traces (the target's and the controller's TCP
position, the observer's F_ext with the running contact motion's thresholds, the diagonal of the stiffness
being applied); each FSM transition; at each perception request the frame (its RGB rendered while the run
goes on, logged once done) and the box pose; with each plan the grid (OG, and OG* when reorganizing) with
goal, start and u, the same drawn into the camera image and, when reorganizing, the detected items; every
``viz.scene_3d_period_s`` the robot's skeleton (from the controller's model), and the items and the
human's hand when they moved (ground truth, for the viewer only).
"""

from __future__ import annotations

from collections import deque

import numpy as np
from scipy.spatial.transform import Rotation

from cobot_fill.planning import ContactDetectionMotion
from cobot_fill.strategy.reorganize import match_reorganized
from cobot_fill.task.events import PerceptionEvent, PlanEvent
from cobot_fill.task.report import body_kinds_of
from cobot_fill.viz import RunRecorder

_NO_THRESHOLD = np.full(3, np.nan)


class TaskRecording:
    """Hooks that feed ``recorder`` from ``task`` (a :class:`~cobot_fill.task.box_filling.BoxFillingTask`)."""

    def __init__(self, task, recorder: RunRecorder) -> None:
        self.task = task
        self.recorder = recorder
        config = task.config
        self.every = config.viz.decimation_ticks
        self.images = config.viz.images
        self.scene_period_s = config.viz.scene_3d_period_s
        self._count = 0
        self._next_scene_s = 0.0
        self._transitions_seen = 0
        self._camera = None
        """The camera model of the last perception request (to draw plans into its image)."""
        kinds = body_kinds_of(task.world, config)
        names = task.world.item_names()
        self._cylinders = [name for name, kind in zip(names, kinds, strict=True) if kind.shape == "cylinder"]
        self._cartons = [name for name, kind in zip(names, kinds, strict=True) if kind.shape == "carton"]
        self._item_radius = np.array([kind.width_m / 2 for kind in kinds if kind.shape == "cylinder"])
        self._item_height = np.array([kind.height for kind in kinds if kind.shape == "cylinder"])
        self._half_sizes = np.array([np.array(kind.size_m) / 2 for kind in kinds if kind.shape == "carton"])
        self._cartons_logged: np.ndarray | None = None
        self._plan_height = config.scene.items.min_height_m  # plans are drawn at the lowest items' tops
        self._box_item_radius = config.scene.items.item_kinds[0].width_m / 2  # Alg. 2's items: the first kind
        box = config.scene.box
        self._inner = (box.inner_length_m, box.inner_width_m)
        self._wall = box.wall_height_m
        self._frames: deque = deque()
        """Looks' frames waiting for their RGB: (time, Future of the RGB, depth)."""
        self._items_logged: np.ndarray | None = None
        self._hand_logged: np.ndarray | None = None
        """The items and the hand as last logged: what has not moved is not logged again."""
        task.runner.tick_hooks.append(self._on_tick)
        task.observers.append(self._on_event)
        recorder.log_state(task.now, task.state)

    def _log_transitions(self) -> None:
        record = self.task.record
        for time_s, state, note in record.transitions[self._transitions_seen:]:
            self.recorder.log_state(time_s, state, note)
        self._transitions_seen = len(record.transitions)

    def _on_tick(self) -> None:
        self._count += 1
        if self._count % self.every:
            return
        # Every ``every`` ticks: what happened since (logged at its own time), then the traces' row.
        task = self.task
        if len(task.record.transitions) > self._transitions_seen:
            self._log_transitions()
        if self._frames and self._frames[0][1].done():
            self._log_frame(*self._frames.popleft())
        runner = task.runner
        controller = runner.controller
        now = task.now
        motion = runner.motion
        threshold = (motion.threshold_lines_in_robot() if isinstance(motion, ContactDetectionMotion)
                     else _NO_THRESHOLD)
        self.recorder.add_sample(now, runner.target.position, controller.dynamics.tcp_position,
                                 controller.external_wrench()[:3], threshold, np.diag(controller.stiffness.stiffness))
        if now >= self._next_scene_s:
            self._next_scene_s = now + self.scene_period_s
            world = task.world
            items = np.array([world.body_pose(name)[0] for name in self._cylinders]).reshape(-1, 3)
            cartons = self._carton_rows(world)
            hand = world.human.hand_position.copy() if world.human is not None else None
            # The robot at every sample; the items and the hand when they moved.
            items = items if _moved(items, self._items_logged) else None
            # (a carton's centre and the tip of its length: one that turns in place moves the tip)
            moved = None if cartons is None else np.vstack([cartons[:, :3], cartons[:, 10:13]])
            cartons = cartons if moved is not None and _moved(moved, self._cartons_logged) else None
            hand = hand if _moved(hand, self._hand_logged) else None
            self.recorder.log_scene(now, controller.dynamics.skeleton(), items, hand, item_radius_m=self._item_radius,
                                    item_height_m=self._item_height,
                                    cartons=None if cartons is None else cartons[:, :10])
            self._items_logged = self._items_logged if items is None else items
            self._cartons_logged = self._cartons_logged if cartons is None else moved
            self._hand_logged = self._hand_logged if hand is None else hand

    def _carton_rows(self, world) -> np.ndarray | None:
        """Per carton: centre, half sizes, quaternion (x, y, z, w) and the tip of its length, in R."""
        if not self._cartons:
            return None
        rows = []
        for name, half in zip(self._cartons, self._half_sizes, strict=True):
            position, rotation = world.body_pose(name)
            quaternion = Rotation.from_matrix(rotation).as_quat()  # x, y, z, w: rerun's order
            rows.append(np.concatenate([position, half, quaternion, position + rotation[:, 0] * half[0]]))
        return np.array(rows)

    def _on_event(self, task, event) -> None:
        if isinstance(event, PerceptionEvent):
            self._camera = event.frame.camera
            if self.images:
                # The task reads no RGB of a look (but when reorganizing): it renders while the run goes on,
                # and is logged once there.
                self._frames.append((event.time_s, self.task.world.camera.rgb_for(event.frame), event.frame.depth))
            self.recorder.log_box(event.time_s, event.box.box_in_robot, self._inner, self._wall)
            fused = self.task.perception.heights
            if fused is not None:
                self.recorder.log_heightmap(event.time_s, fused.heights, fused.confidence, fused.resolution)
            if not event.static:
                self.recorder.log_text(event.time_s, "fsm/state", "scene not static: waiting", level="WARN")
        elif isinstance(event, PlanEvent):
            self._log_plan(event)

    def _in_image(self, box_in_robot: np.ndarray, xy_b: np.ndarray) -> np.ndarray:
        """Pixels of points (N x 2) of B at the items' top height."""
        points = np.column_stack([xy_b, np.full(len(xy_b), self._plan_height)])
        return self._camera.project(points @ box_in_robot[:3, :3].T + box_in_robot[:3, 3])

    def _log_plan(self, event: PlanEvent) -> None:
        recorder, placement, t = self.recorder, event.placement, event.time_s
        overlay = {} if placement is None else {"goal_cell": placement.goal_cell, "start_cell": placement.start_cell,
                                                "size_rc": placement.size_rc}
        reorganizing = self.task.reorganizing
        # In a layered box, the grid the plan was made on (the layer's); else the fused OG.
        recorder.log_grid(t, event.grid if self.task.config.layered else event.occupancy,
                          **({} if reorganizing else overlay))
        if reorganizing:
            recorder.log_grid(t, event.grid, root="grid_star", **overlay)
        if self._camera is None:
            return
        pose = event.box.box_in_robot
        if placement is None:
            recorder.log_camera_plan(t, None, None)
        else:
            side_xy = np.array(placement.size_rc[::-1]) * self.task.perception.grid.resolution
            square = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]) * side_xy
            recorder.log_camera_plan(t, self._in_image(pose, square + placement.goal_xy),
                                     self._in_image(pose, square + placement.start_xy))
        if reorganizing and event.detected_xy:
            done = match_reorganized(event.detected_xy, event.reorganized_xy, self.task.config.task.reorganize_match_m)
            pixels = self._in_image(pose, np.array(event.detected_xy))
            edge = self._in_image(pose, np.array(event.detected_xy[:1]) + [self._box_item_radius, 0.0])
            recorder.log_detected_items(t, pixels, done, float(np.linalg.norm(edge[0] - pixels[0])))

    def _log_frame(self, time_s: float, rgb_job, depth: np.ndarray) -> None:
        """A look's frame, once its RGB (``rgb_job``, a Future) is rendered."""
        self.recorder.log_frame(time_s, rgb_job.result(), depth)

    def close(self) -> None:
        self._log_transitions()
        while self._frames:
            self._log_frame(*self._frames.popleft())
        self.recorder.close()


def _moved(new: np.ndarray | None, old: np.ndarray | None, tolerance_m: float = 5e-4) -> bool:
    """Whether a part of the scene is worth logging again: it appeared, or a point of it moved by more than
    ``tolerance_m`` (half a millimetre: nothing a viewer sees)."""
    if new is None:
        return False
    return old is None or new.shape != old.shape or float(np.max(np.abs(new - old), initial=0.0)) > tolerance_m


def record_task(task, *, path=None, spawn: bool = False) -> TaskRecording:
    """Start recording ``task`` to ``path`` (.rrd) and/or a spawned viewer."""
    recorder = RunRecorder(path=path, spawn=spawn, application_id="cobot_fill",
                           recording_id=f"{task.config.name}-seed{task.config.seed}", reorganize=task.reorganizing,
                           layered=task.config.layered)
    return TaskRecording(task, recorder)


__all__ = ["TaskRecording", "record_task"]
