"""The report's ground-truth judge of placements: :class:`PlacementJudge` watches the task's placed
events (:class:`~cobot_fill.task.events.PlacedEvent`) and, once the arm has left an item, reads the item's settled
pose from the simulator and compares it with the goal the strategy chose (:class:`PlacementResult`). It
judges, never steers: the robot itself only ever saw camera frames. ``cobot_fill.task.report`` re-exports
what is here.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from pydantic import Field

from cobot_fill.config.models import ItemKind, ScenarioConfig
from cobot_fill.sim.items import body_kinds
from cobot_fill.strategy.box import BoxGeometry, pose_matrix
from cobot_fill.task.events import PlacedEvent
from cobot_fill.task.report_models import ReportModel

#: An item whose settled centre stands further than this above or below half its height over the box
#: floor is not on the floor (it rests on something, or lies on its side) [m].
ON_FLOOR_TOLERANCE_M = 0.005


class PlacementResult(ReportModel):
    """One item the robot placed: its goal, where it settled once the arm had left, and the verdict."""

    iteration: int = Field(description="index of the iteration (pick-and-place cycle) in the run")
    time_s: float = Field(description="sim time the arm had left the item [s]")
    item: str | None = Field(description="the simulator's body (ground truth); None: no item under the release")
    kind: str | None = Field(default=None, description="the item's kind (ground truth), e.g. 'carton 100 x 60 x 50 mm'")
    goal_cell: tuple[int, int]
    start_cell: tuple[int, int]
    direction: tuple[float, float] | None = Field(description="u in B (None: start = goal)")
    goal_xy_m: tuple[float, float] = Field(description="where the plan puts the item's centre in B [m]: where its "
                                                       "slide (and seat) should leave it, against what it is slid "
                                                       "to; in a regular fill, the goal subgrid's centre")
    planned_yaw_deg: float | None = Field(default=None, description="a carton's planned yaw in B (0: its length "
                                                                     "along B's x) [deg]; None for a cylinder")
    yaw_error_deg: float | None = Field(default=None, description="a carton's settled yaw from the planned one, "
                                                                   "modulo a half turn [deg]")
    settled_xy_m: tuple[float, float] | None = Field(description="the item's centre in B once the arm had left [m]")
    position_error_m: float | None = Field(description="|settled - goal| in B's plane [m]")
    tilt_deg: float | None = Field(description="the item's axis from the box's vertical [deg]")
    on_floor: bool = Field(description="the item stands on the surface it was planned on: the floor, or its "
                                       "layer's (within the support tolerance)")
    layer: int = Field(default=0, description="the layer it was planned on (0: the floor; task.max_layers)")
    in_goal_footprint: bool = Field(description="the settled centre lies inside the goal subgrid's square")
    slide_ok: bool = Field(description="the place primitive ended in contact (or at its travel bound: "
                                       "additions.slide_bound)")
    slide_bounded_axes: tuple[str, ...] = Field(default=(), description="the slide's axes (of B) that stopped "
                                                "at its travel bound, not on a contact: the item went "
                                                "planning.slide_overrun_m past where its contact was "
                                                "expected and met nothing (additions.slide_bound)")
    success: bool = Field(description="slide ok, within task.placement_tolerance_m of the goal, upright, on the "
                                      "floor, a carton turned less than task.placement_max_yaw_deg")
    failure: str | None = Field(description="the first reason it is not a success, by kind (None: a success): "
                                            "slide failed, jam (peg-in-hole: let go on something above "
                                            "the floor), no item under the hand, off the goal, tilted, "
                                            "not on the floor, turned")
    cause: str = Field(description="every reason it is not a success, in words ('' when it is)")
    final_xy_m: tuple[float, float] | None = Field(description="the item's centre in B at the end of the run [m]")
    final_tilt_deg: float | None = Field(default=None, description="its tilt from the box's vertical at the end of "
                                                                  "the run [deg]")
    settled_bottom_m: float | None = Field(default=None, description="its bottom's height over the floor once the "
                                                                    "arm had left [m]")
    final_bottom_m: float | None = Field(default=None, description="... and at the end of the run [m]: a drop means "
                                                                  "it was pushed off the surface it stood on")
    moved_after_m: float | None = Field(description="how far it moved between settling and the end of the run [m]")


def true_box_in_robot(world) -> np.ndarray:
    """T_B^R as the simulator has it (its site ``box_frame``): ground truth, for judging only."""
    origin, rotation = world.site_pose("box_frame")
    return pose_matrix(rotation, origin)


def tilt_deg(box_in_robot: np.ndarray, item_rotation: np.ndarray) -> float:
    """The angle between an item's axis (the z column of its rotation in R) and the box's vertical [deg]."""
    axes_in_box = BoxGeometry.rotate_to_box(item_rotation.T, box_in_robot).T  # the item's axes in B, as columns
    return math.degrees(math.acos(min(1.0, abs(float(axes_in_box[2, 2])))))


class PlacementJudge:
    """The report's ground-truth observer of placements (see the module docstring). Attach it to a task's
    observers; :meth:`finish` adds where each item stands at the end."""

    def __init__(self, world, config: ScenarioConfig) -> None:
        self.world = world
        self.config = config
        self.box = BoxGeometry.from_config(config.scene.box)
        self.results: list[PlacementResult] = []
        self.kinds = body_kinds_of(world, config)
        """The kind of every item body (ground truth), ``world.item_names()`` order."""

    def __call__(self, _task, event) -> None:
        if isinstance(event, PlacedEvent):
            self.results.append(self.judge(event))

    def _in_box(self, name: str) -> tuple[np.ndarray, float]:
        """(centre in the true B (3,), tilt [deg]) of an item now."""
        box_in_robot = true_box_in_robot(self.world)
        position, item_rotation = self.world.body_pose(name)
        return BoxGeometry.to_box(position, box_in_robot), tilt_deg(box_in_robot, item_rotation)

    def _goal_in_true_box(self, event: PlacedEvent) -> np.ndarray:
        """The planned centre in the simulator's B. Perception resolves the box's 180 deg symmetry on its
        own, so its B may sit at the opposite corner of the simulator's: then the goal is mirrored."""
        _, rotation = self.world.site_pose("box_frame")
        goal = np.array(event.placement.goal_xy if event.expected_xy is None else event.expected_xy)
        if float(rotation[:, 0] @ event.box_in_robot[:3, 0]) < 0.0:  # the two B's x axes opposed
            goal = np.array(self.box.size_xy) - goal
        return goal

    def judge(self, event: PlacedEvent) -> PlacementResult:
        config, placement = self.config, event.placement
        task = config.task
        goal = self._goal_in_true_box(event)
        item = None
        if event.release_tcp is not None:
            names = self.world.item_names()
            centres = np.array([self.world.body_pose(n)[0] for n in names])
            distances = np.linalg.norm(centres[:, :2] - event.release_tcp[:2], axis=1)
            # Of the items under the hand, the highest below it (in a stack, the one just let go).
            under = [k for k in range(len(names)) if distances[k] <= self.kinds[k].width_m / 2
                     and centres[k, 2] < event.release_tcp[2]]
            if under:
                item = names[max(under, key=lambda k: centres[k, 2])]
        kind = None if item is None else self.kinds[self.world.item_names().index(item)]
        carton = kind is not None and kind.shape == "carton"
        common = dict(iteration=event.iteration, time_s=event.time_s, item=item,
                      kind=None if kind is None else kind.label, goal_cell=placement.goal_cell,
                      planned_yaw_deg=math.degrees(placement.yaw_rad) if carton else None,
                      start_cell=placement.start_cell, direction=placement.direction, goal_xy_m=tuple(goal),
                      slide_ok=event.slide_ok, slide_bounded_axes=event.bounded_axes, final_xy_m=None,
                      moved_after_m=None, layer=event.layer)
        if item is None:
            return PlacementResult(**common, settled_xy_m=None, position_error_m=None, tilt_deg=None, on_floor=False,
                                   in_goal_footprint=False, success=False,
                                   failure=("jam" if event.jammed else "slide failed") if not event.slide_ok
                                   else "no item under the hand",
                                   cause=event.cause or "no item under the hand at release")
        local, tilt = self._in_box(item)
        error = float(np.hypot(*(local[:2] - goal)))
        subgrid_center = goal if event.expected_xy is None else self._goal_in_true_box(replace(event, expected_xy=None))
        half_subgrid = 0.5 * np.array(placement.size_rc[::-1]) * config.perception.grid_resolution_m  # (x, y)
        in_footprint = bool(np.all(np.abs(local[:2] - subgrid_center) <= half_subgrid))
        on_floor = abs(float(local[2]) - kind.height / 2 - event.layer_surface_m) <= (
            config.strategy.support.tolerance_m if event.layer else ON_FLOOR_TOLERANCE_M)
        yaw_error = None
        if carton:
            x_in_box = BoxGeometry.rotate_to_box(self.world.body_pose(item)[1][:, 0], true_box_in_robot(self.world))
            yaw_error = math.degrees(abs(math.remainder(math.atan2(x_in_box[1], x_in_box[0]) - placement.yaw_rad,
                                                        math.pi)))
        failures = [(kind, words) for kind, words, failed in (
            ("jam" if event.jammed else "slide failed", event.cause, not event.slide_ok),
            ("off the goal", f"settled {error * 1000:.1f} mm from the goal", error > task.placement_tolerance_m),
            ("tilted", f"tilted {tilt:.1f} deg", tilt >= task.placement_max_tilt_deg),
            ("not on the floor", "not on the floor", not on_floor),
            ("turned", f"turned {yaw_error or 0.0:.1f} deg from the planned yaw",
             yaw_error is not None and yaw_error > task.placement_max_yaw_deg)) if failed]
        return PlacementResult(**common, settled_xy_m=(float(local[0]), float(local[1])), position_error_m=error,
                               settled_bottom_m=float(local[2]) - kind.height / 2,
                               yaw_error_deg=yaw_error, tilt_deg=tilt, on_floor=on_floor,
                               in_goal_footprint=in_footprint,
                               success=not failures, failure=failures[0][0] if failures else None,
                               cause="; ".join(words for _, words in failures))

    def finish(self) -> list[PlacementResult]:
        """The results with where each item stands at the end of the run."""
        finished = []
        for result in self.results:
            if result.item is not None and result.settled_xy_m is not None:
                local, tilt = self._in_box(result.item)
                final = (float(local[0]), float(local[1]))
                height = self.kinds[self.world.item_names().index(result.item)].height
                result = result.model_copy(update={"final_xy_m": final, "final_tilt_deg": tilt,
                                                   "final_bottom_m": float(local[2]) - height / 2,
                                                   "moved_after_m": math.dist(final, result.settled_xy_m)})
            finished.append(result)
        return finished


def body_kinds_of(world, config: ScenarioConfig) -> list[ItemKind]:
    """The kind of every item body of ``world`` (ground truth), in ``world.item_names()`` order."""
    catalogue = config.scene.items.item_kinds
    return [catalogue[k] for k in body_kinds(config.scene, config.human, config.seed)]


__all__ = ["ON_FLOOR_TOLERANCE_M", "PlacementJudge", "PlacementResult", "body_kinds_of", "tilt_deg",
           "true_box_in_robot"]
