"""The FSM's handlers of reorganize mode (``task.mode = "reorganize"``, paper Fig. 11, Alg. 2): look at the
box, take the next item Alg. 2 would move, pick it from the box; when every item is reorganized, wait for
the co-worker or end. :class:`~cobot_fill.task.box_filling.BoxFillingTask` has them; they use its looks,
its records and its triggers (``docs/fsm.md``)."""

from __future__ import annotations

import math
import time

from cobot_fill.planning import PointToPointMotion
from cobot_fill.strategy import plan_reorganization
from cobot_fill.task.causes import EndReason
from cobot_fill.task.events import PlanEvent
from cobot_fill.task.held_item import HeldItem
from cobot_fill.task.look import BoxLook, last_disturbance_s
from cobot_fill.task.place_plan import pick_in_box
from cobot_fill.task.poses import DOWN
from cobot_fill.task.primitives import pick
from cobot_fill.task.record import Iteration


class ReorganizeHandlers:
    """The reorganize-mode states of the box-filling FSM (mixed into its task)."""

    def _do_pick_from_box(self) -> None:
        """Look at the box, take the next item Alg. 2 would move, and pick it from the box."""
        cfg = self.config
        self.perception.begin_iteration()
        look = self._observe_box("retry_pick")
        if look is None:
            return
        if not self._static(look.update.static):
            if not self._static_timed_out():
                self.runner.hold(cfg.task.static_wait_s)
                self.retry_pick()
            return
        step, centers = self._reorganization_step(look)
        if step is None:
            self._all_reorganized()
            return
        if math.dist(step.placement.goal_xy, step.item_xy) <= cfg.task.reorganize_match_m:
            # Already where Alg. 2 would put it: it joins the reorganized list as it stands.
            self.record.reorganized_xy.append(tuple(float(v) for v in step.item_xy))
            self.retry_pick()
            return
        self.record.iterations.append(Iteration(self.now))
        held = self._held
        item_position, rotation = pick_in_box(step.item_xy, [c for k, c in enumerate(centers) if k != step.item_index],
                                              box_in_robot=look.box.box_in_robot, config=cfg)
        result = pick(self.runner, item_position, rotation, item_width_m=held.width_m, item_height_m=held.height_m,
                      grasp_depth_m=held.grasp_depth_m(cfg), guard_m=self._guard_m(), in_box=True)
        if not result.ok:
            self._pick_failed(result.cause)
            return
        self._retries["pick"] = 0
        # Home with the hand turned back to its default yaw: turned, the 0.2 m long hand would reach
        # over the box from home and spoil the camera's view of it.
        self.runner.execute(PointToPointMotion(self.home_position, DOWN.copy(), cfg.planning))
        self.picked()

    def _reorganization_step(self, look: BoxLook):
        """(Alg. 2's next move on the items detected in the last frame, or None when every item is
        reorganized; the items' centres in B)."""
        cfg = self.config
        detected = self.look.perceive(self.perception.detect_items, look.frames[-1], look.box)
        centers = [d.center_xy for d in detected]
        self._held = held = HeldItem.of_kind(cfg.scene.items.item_kinds[0], 0)  # the box's items: the first kind
        start = time.perf_counter()
        step = plan_reorganization(self.perception.probabilities, self.perception.grid.resolution, held.length_m,
                                   centers, self.record.reorganized_xy, match_tolerance=cfg.task.reorganize_match_m,
                                   others_as_obstacles=cfg.additions.reorganize_others_as_obstacles)
        self.strategy_time_s += time.perf_counter() - start
        occupancy = self.perception.probabilities
        self._notify(PlanEvent(self.now, look.box, occupancy if step is None else step.grid, occupancy,
                               None if step is None else step.placement, tuple(centers),
                               tuple(self.record.reorganized_xy)))
        return step, centers

    def _all_reorganized(self) -> None:
        """Every item is reorganized. Where someone may work in the cell (the presence monitor is on), wait
        ``task.item_wait_s`` after the last sign of him the robot saw — a stop or pause for the monitor, a
        reflex, a look that found the box changing — looking again meanwhile; then the run ends."""
        if self.monitor is not None and self.now < self.config.task.item_wait_s + self._last_activity_s():
            self.runner.hold(self.config.task.static_wait_s * 4)
            self.retry_pick()
            return
        self._end(EndReason.EVERY_ITEM_REORGANIZED, self.no_more_items)

    def _last_activity_s(self) -> float:
        """When the robot last saw someone at work [s of sim time] (0: never)."""
        return max(last_disturbance_s(self.runner, self.monitor), self._changed_s)



__all__ = ["ReorganizeHandlers"]
