"""Wire a :class:`~cobot_fill.viz.RunRecorder` to a running task: what is logged, from where, how often.

Every ``viz.decimation_ticks`` ticks a row of the Fig. 9 traces (the target's and the controller's TCP
position, the observer's F_ext, the diagonal of the stiffness being applied); each FSM transition; at each
perception request the frame, and with each plan the grid with goal, start and u and the box pose; every
``viz.scene_3d_period_s`` the robot's skeleton (from the controller's model), the items and the human's
hand (ground truth, for the viewer only).
"""

from __future__ import annotations

import numpy as np

from cobot_fill.strategy import subgrid_size
from cobot_fill.task.fsm import STATES
from cobot_fill.viz import RunRecorder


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
        items = config.scene.items
        self._item_radius, self._item_height = items.diameter_m / 2, items.height_m
        self._size = subgrid_size(items.diameter_m, config.perception.grid_resolution_m)
        box = config.scene.box
        self._inner = (box.inner_length_m, box.inner_width_m)
        self._wall = box.wall_height_m
        task.runner.tick_hooks.append(self._on_tick)
        task.observers.append(self._on_event)
        recorder.log_state(task.now, task.state)

    def _on_tick(self) -> None:
        self._count += 1
        task = self.task
        record = task.record
        if len(record.transitions) > self._transitions_seen:
            for time_s, state, note in record.transitions[self._transitions_seen:]:
                self.recorder.log_state(time_s, state, note)
            self._transitions_seen = len(record.transitions)
        if self._count % self.every:
            return
        runner = task.runner
        controller = runner.controller
        now = task.now
        self.recorder.add_sample(now, runner.target.position, controller.dynamics.tcp_position,
                                 controller.external_wrench()[:3], np.diag(controller.stiffness.stiffness))
        if now >= self._next_scene_s:
            self._next_scene_s = now + self.scene_period_s
            world = task.world
            items = np.array([world.body_pose(name)[0] for name in world.item_names()]).reshape(-1, 3)
            hand = world.human.hand_position if world.human is not None else None
            self.recorder.log_scene(now, controller.dynamics.skeleton(), items, self._item_radius, self._item_height,
                                    hand)

    def _on_event(self, task, kind: str, payload: dict) -> None:
        now = task.now
        if kind == "perception":
            frame = payload["frame"]
            if self.images:
                self.recorder.log_frame(now, frame.rgb, frame.depth)
            box = payload["box"]
            self.recorder.log_box(now, box.box_in_robot, self._inner, self._wall)
            if not payload["static"]:
                self.recorder.log_text(now, "fsm/state", "scene not static: waiting", level="WARN")
        elif kind == "plan":
            grid = payload["grid"] if payload["grid"] is not None else task.perception.probabilities
            placement = payload["placement"]
            if placement is None:
                self.recorder.log_grid(now, grid)
            else:
                self.recorder.log_grid(now, grid, goal_cell=placement.goal_cell, start_cell=placement.start_cell,
                                       size_cells=placement.size_cells)

    def close(self) -> None:
        task = self.task
        for time_s, state, note in task.record.transitions[self._transitions_seen:]:
            self.recorder.log_state(time_s, state, note)
        self._transitions_seen = len(task.record.transitions)
        self.recorder.close()


def record_task(task, *, path=None, spawn: bool = False) -> TaskRecording:
    """Start recording ``task`` to ``path`` (.rrd) and/or a spawned viewer."""
    recorder = RunRecorder(path=path, spawn=spawn, application_id="cobot_fill",
                           recording_id=f"{task.config.name}-seed{task.config.seed}", states=STATES)
    return TaskRecording(task, recorder)


__all__ = ["TaskRecording", "record_task"]
