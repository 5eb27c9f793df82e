"""The FSM's *Place* state (paper 3.5, ``docs/fsm.md``): the slide along u (eq. 10's direction) with the
adaptive stiffness, the seat, the release and the retreat, then the placement booked and told to the
observers. :class:`~cobot_fill.task.box_filling.BoxFillingTask` has these handlers; they use its plan, its
records and its triggers."""

from __future__ import annotations

import numpy as np

from cobot_fill.task import clearances
from cobot_fill.task.causes import Cause
from cobot_fill.task.events import PlacedEvent
from cobot_fill.task.finger_gap import close_finger_gap
from cobot_fill.task.slide import CLEAR_PADS_M, slide_and_release


class PlaceHandlers:
    """The *Place* state of the box-filling FSM (mixed into its task)."""

    def _do_place(self) -> None:
        self.carry.disarm()  # over the box: the slide and the release watch the item from here
        if not self._holding():
            self._item_lost()
            return
        release: list[np.ndarray] = []

        def remember_release() -> None:
            if not release and not self.gripper.grasped:
                release.append(self.runner.tcp_position.copy())

        self._placing = True
        self.runner.tick_hooks.append(remember_release)
        result = self._slide_and_release()
        self.runner.tick_hooks.remove(remember_release)
        self._placing = False
        if result.cause == Cause.DISTURBED:
            self._fail(Cause.DISTURBED)
            self._retries["replan"] += 1
            self._note("disturbed: re-planning with the item held")
            self.replan()  # from out of the camera's view (Looking.box_from_observe)
            return
        self._retries["replan"] = 0
        if not result.ok:
            self._fail(result.cause)
        self._placed(result, release[0] if release else None)

    def _slide_and_release(self):
        """The slide along u (eq. 10's direction) with the adaptive stiffness, the seat, the release and the
        retreat; a disturbance (the monitor stopped the arm, a reflex: the human may have moved the box or
        taken an item) ends it to re-plan, while re-plans are left."""
        plan, box, additions, runner = self._plan, self._box, self.config.additions, self.runner
        rotation = box.box_in_robot[:3, :3]
        seat = None if plan.seat_b is None else rotation @ np.array([*plan.seat_b, 0.0])
        stops, reflexes = len(runner.stops), len(runner.reflexes)

        def disturbed() -> bool:
            return len(runner.stops) > stops or len(runner.reflexes) > reflexes

        may_replan = self._retries["replan"] < self.config.task.max_retries
        held = self._held
        retreat, slowly = clearances.retreat_m(self.config, plan.layer_surface_m, held.height_m,
                                               held.grasp_depth_m(self.config), CLEAR_PADS_M)
        push = None if plan.gap_push_b is None else rotation @ np.array([*plan.gap_push_b, 0.0])
        after_release = None if push is None else lambda result: close_finger_gap(
            runner, push, half_width_m=held.width_m / 2, grasp_depth_m=held.grasp_depth_m(self.config), result=result)
        return slide_and_release(runner, plan.targets.direction,
                                 axes=rotation if additions.slide_axes_in_box_frame else None, seat=seat,
                                 second_pass=additions.second_slide_pass,
                                 bound=plan.expected_tcp if additions.slide_bound or plan.bounded_at_edge else None,
                                 disturbed=disturbed if may_replan else None, retreat_height_m=retreat,
                                 clear_pads_m=slowly, stiff_vertical=plan.layer > 0,
                                 hover_m=clearances.hover_m(plan.layer), after_release=after_release,
                                 expected=plan.expected_tcp if additions.guarded_slide else None)

    def _placed(self, result, release_tcp: np.ndarray | None) -> None:
        """Book the placement (where the hand let go, in B), tell the observers, and go on."""
        plan, box = self._plan, self._box
        jammed, self._jam = self._jam, ""
        iteration = self.record.iterations[-1]
        if release_tcp is not None:
            local = np.linalg.inv(box.box_in_robot) @ np.append(release_tcp, 1.0)
            iteration.release_xy = (float(local[0]), float(local[1]))
        if not self.config.additions.plan_during_pick:
            self._go_home()
        iteration.end_s = self.now
        iteration.ok = result.ok and not jammed
        self.record.placed += 1
        slides = [e for e in result.events if e.motion in ("slide", "slide_again")]
        self._notify(PlacedEvent(self.now, len(self.record.iterations) - 1, plan.placement, box.box_in_robot,
                                 release_tcp, result.ok and not jammed, jammed or result.cause, bool(jammed),
                                 plan.expected_xy_b, slides[-1].bounded_axes if slides else (), plan.layer,
                                 plan.layer_surface_m))
        if self.reorganizing:
            final = iteration.release_xy if iteration.release_xy is not None else plan.placement.goal_xy
            self.record.reorganized_xy.append((float(final[0]), float(final[1])))
            self.reorganized()
            return
        self.placed()



__all__ = ["PlaceHandlers"]
