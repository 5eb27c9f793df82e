"""Heights the held item and the open hand keep over the box (``docs/fsm.md``, ``docs/strategy.md``): over
the stacks and the walls on the way to the start, how far a put-down may feel downwards, whether it lands
on a neighbour, and the retreat after a release. Pure functions of the config, the plan's surfaces and the
held item [m, above the box floor unless said otherwise]."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cobot_fill.config.models import ScenarioConfig
from cobot_fill.strategy.grid_geometry import surface_under
from cobot_fill.task.held_item import HeldItem

#: How far the open hand rises after a release on one layer [m].
RETREAT_M = 0.10
#: On a layer above the floor the held item slides this far above the tops it was put down on [m]: slid
#: on them, a cylinder's bottom edge caught on the rim of the next one below across the gap between them.
LAYER_HOVER_M = 0.003
#: In a layered box, the open hand rises slowly until its pads are this far over the wall tops [m].
PADS_OVER_WALL_M = 0.005
#: A put-down feels this much deeper than the tallest stack over the plan's surface, plus the clearance [m].
PUT_DOWN_EXTRA_TRAVEL_M = 0.05
#: A put-down with something standing this much above its layer's surface [m] within
#: :data:`PUT_DOWN_ROOM_M` of the item's outline (or under a finger plate) lands on a neighbour: with
#: ``additions.retarget_goals`` on one layer its goal is passed over for one with a clear start. In nearly
#: full boxes of mixed items a 70 mm cylinder put down in a hole the contact map showed 2 mm wider than it
#: stopped on the neighbours' rims, again and again (9 runs met 9 collision reflexes lowering so).
ON_A_NEIGHBOUR_M = 0.01
#: The room a cylinder's put-down needs around its outline on the contact map [m]: the grasp's and the
#: perception's error. A carton is not checked: its start keeps ``task.start_clearance_m`` off the grid's
#: occupied cells, and with this room 10 of 78 cartons, with none 4 of 77, went to goals they then missed.
PUT_DOWN_ROOM_M = 0.004


def tallest_m(config: ScenarioConfig, contact_map) -> float:
    """How high above the floor a held item's bottom must pass on its way over the box [m]: the tallest
    item the box may hold; in a layered box the tallest stack its height map shows (``contact_map[0]``; at
    least one item above the floor), and the walls."""
    if not config.layered:
        return config.scene.items.max_height_m
    shown = float(np.max(contact_map[0], initial=0.0)) if contact_map is not None else config.stack_height_m
    return max(shown, config.scene.items.max_height_m, config.scene.box.wall_height_m)


@dataclass(frozen=True)
class PutDownHeights:
    """Where a put-down begins and how far it may feel down (in R and along -z) [m]."""

    above_start: np.ndarray
    """The TCP over the start, the held item's bottom ``task.clearance_m`` over the tallest stack."""
    layer_tcp_z: float
    """The TCP's height, in R, with the item standing on its layer's surface."""
    max_travel_m: float
    """How far the descent may go before it gives up."""


def put_down_heights(config: ScenarioConfig, start_position: np.ndarray, tallest: float, tcp_above_bottom_m: float,
                     box_floor_z_m: float, layer_surface_m: float) -> PutDownHeights:
    """The heights of a put-down at ``start_position`` (R) with the TCP ``tcp_above_bottom_m`` over the held
    item's bottom, the box floor at ``box_floor_z_m`` in R and the plan's layer at ``layer_surface_m``."""
    clearance = config.task.clearance_m
    above = start_position + [0.0, 0.0, tallest + clearance + tcp_above_bottom_m]
    return PutDownHeights(above, box_floor_z_m + layer_surface_m + tcp_above_bottom_m,
                          tallest - layer_surface_m + clearance + PUT_DOWN_EXTRA_TRAVEL_M)


def retreat_m(config: ScenarioConfig, layer_surface_m: float, item_height_m: float, grasp_depth_m: float,
              clear_pads_m: float) -> tuple[float, float]:
    """How far the open hand rises after a release, and how much of that slowly: :data:`RETREAT_M`, the
    first ``clear_pads_m`` slowly; in a layered box until the fingertips are ``task.clearance_m`` over the
    walls and the tallest stack the box may hold, slowly until they are over the walls (a pad lifted fast
    along a wall sticks and slips on it: a torque step over Franka's rate limit)."""
    if not config.layered:
        return RETREAT_M, clear_pads_m
    fingertips = layer_surface_m + item_height_m - grasp_depth_m
    wall = config.scene.box.wall_height_m
    retreat = max(RETREAT_M, max(config.stack_height_m, wall) + config.task.clearance_m - fingertips)
    return retreat, min(retreat, max(clear_pads_m, wall - fingertips + PADS_OVER_WALL_M))


def hover_m(layer: int) -> float:
    """How far above the tops it was put down on a held item slides on ``layer`` [m] (0 on the floor)."""
    return LAYER_HOVER_M if layer > 0 else 0.0


def lands_on_a_neighbour(plan, held: HeldItem, contact_map: tuple[np.ndarray, float] | None,
                         box_in_robot: np.ndarray) -> bool:
    """Whether the put-down of ``plan`` (a :class:`~cobot_fill.task.place_plan.PlacePlan`) lands a cylinder
    on something standing on its layer: above it by :data:`ON_A_NEIGHBOUR_M` under the plates or within
    :data:`PUT_DOWN_ROOM_M` of its outline on the contact map (``feel_for_floor`` would then search around
    the start). A carton: False (:data:`PUT_DOWN_ROOM_M`)."""
    if held.is_carton:  # its start keeps the start clearance off the grid's occupied cells
        return False
    surface = plan.start_surface_m
    if contact_map is not None:
        heights, cell = contact_map
        start = np.linalg.inv(box_in_robot) @ np.append(plan.targets.start_position, 1.0)
        room = held.length_m + 2 * PUT_DOWN_ROOM_M  # the cylinder's diameter and the room all round
        surface = max(surface, surface_under(heights, cell, (float(start[0]), float(start[1])), (room, room),
                                             circle=True))
    return surface - plan.layer_surface_m > ON_A_NEIGHBOUR_M


__all__ = ["LAYER_HOVER_M", "ON_A_NEIGHBOUR_M", "PADS_OVER_WALL_M", "PUT_DOWN_ROOM_M", "PutDownHeights", "RETREAT_M",
           "hover_m", "lands_on_a_neighbour", "put_down_heights", "retreat_m", "tallest_m"]
