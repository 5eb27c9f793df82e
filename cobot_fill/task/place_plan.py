"""One placement planned from the fused occupancy grid (paper 3.2-3.3): Alg. 1 on the grid for the held
item's footprint and orientations (goals given up count as occupied, one-cell gaps closed with
``additions.close_gaps``; ``strategy.method = "peg_in_hole"``
keeps its goal and puts the start there), eq. 10 into R, and what shapes the motions there — the start
clearance (``additions.start_clearance``), the seat direction (``additions.seat``), the hand's finger
axis (a cylinder's along a box diagonal, a carton's across its width at the orientation chosen) and
where the slide should leave the item (:func:`~cobot_fill.strategy.grid_geometry.expected_center_in_box`).
Pure: grids, poses and the config (read once into a :class:`PlaceContext`) in, a :class:`PlacePlan` out.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from cobot_fill import franka
from cobot_fill.config.models import ScenarioConfig
from cobot_fill.strategy import BoxGeometry, Placement, PlacementTargets, placement_in_robot_frame
from cobot_fill.strategy.grid_geometry import (
    STANDS_ABOVE_M,
    close_single_cell_gaps,
    expected_center_in_box,
    expected_center_on_heights,
    finger_axis_in_box,
    pick_finger_axis,
    plate_points,
    plate_reach_m,
    plates_inside_walls,
    seat_direction_in_box,
    start_clearance_shift,
    surface_under,
    surface_under_plates,
)
from cobot_fill.strategy.hand import HandOutline
from cobot_fill.strategy.layers import SupportedSlide, plan_on_layers
from cobot_fill.strategy.rules import plan_with_rule
from cobot_fill.task.clearances import lands_on_a_neighbour
from cobot_fill.task.finger_gap import gap_push_in_box, plate_room
from cobot_fill.task.held_item import FINGER_HALF_WIDTH_M, FINGER_PLATE_M, HeldItem
from cobot_fill.task.place_context import PlaceContext, layering_of
from cobot_fill.task.poses import hand_rotation
from cobot_fill.task.slide_end import within_standing

#: Below the wall tops, the finger plates are put down at least this far inside the walls [m].
PLATES_OFF_WALLS_M = 0.002
#: In a layered box, a cylinder's put-down point may move this far across u [m] ...
ACROSS_OFFSETS_M = (0.002, -0.002, 0.004, -0.004)
#: ... when its slide then ends at least this much nearer its goal subgrid's centre [m].
ACROSS_GAIN_M = 0.002


@dataclass(frozen=True)
class PlacePlan:
    """A placement and how to carry it out: the targets in R (the start shifted by the clearance), the
    hand's rotation over the start, where to seat the item after the slide (unit 2-vector in B, or None),
    the grid it was planned on, where the slide should leave the item's centre (in B [m]), the highest
    surface under the item where it is put down, above the floor [m] (0 without a height map), and where
    the TCP is when the item's centre is there (in R [m]: the start target moved by as much)."""

    placement: Placement
    targets: PlacementTargets
    rotation: NDArray[np.float64]
    seat_b: NDArray[np.float64] | None
    grid: NDArray[np.float64]
    expected_xy_b: tuple[float, float]
    start_surface_m: float = 0.0
    expected_tcp: NDArray[np.float64] | None = None
    layer: int = 0
    """The layer the item goes on (0: the floor; ``task.max_layers``)."""
    layer_surface_m: float = 0.0
    """The height of that layer's surface above the floor [m], as the height map shows it."""
    bounded_at_edge: bool = False
    """In a box filled in layers: the slide is stopped at ``expected_tcp``, where the item would leave the
    positions it may stand at (a layer's support, the hand's body clear of the stacks;
    :class:`~cobot_fill.strategy.layers.SupportedSlide`), whether or not ``additions.slide_bound`` is on."""
    gap_push_b: NDArray[np.float64] | None = None
    """``additions.close_finger_gap``: the push after the release that closes a carton's plate gap (unit
    2-vector in B; :func:`~cobot_fill.task.finger_gap.gap_push_in_box`), or None."""


#: Subgrids given up as goals: (top-left cell, (rows, cols)) each.
Goals = Sequence[tuple[tuple[int, int], tuple[int, int]]]


@dataclass(frozen=True)
class _Chosen:
    """Alg. 1's choice: the placement, its layer (0: the floor), the layer's surface [m], the slide checked
    along its way (None: nothing checked)."""

    placement: Placement
    layer: int = 0
    layer_m: float = 0.0
    slide: SupportedSlide | None = None


@dataclass(frozen=True)
class _Grip:
    """The held item at its placement: a carton or a disc, its (x, y) extent in B [m], the finger axis in B
    (unit 2-vector), its surface (layer, height [m]), how far the finger plates' bottom edge is over the
    item's bottom [m], and whether that edge passes over the wall tops there."""

    carton: bool
    extent: tuple[float, float]
    axis_b: NDArray[np.float64]
    layer: int
    layer_m: float
    fingertips_up_m: float
    plates_clear_walls: bool

    @property
    def reach_m(self) -> float:
        """How far from the item's centre the plates begin along the finger axis [m]."""
        return plate_reach_m(self.axis_b, self.extent, circle=not self.carton)


def grid_without_goals(grid: NDArray[np.float64], goals: Goals) -> NDArray[np.float64]:
    """``grid`` with the subgrids ``goals`` ((top-left cell, (rows, cols)) each) marked occupied (a copy
    if any)."""
    if not goals:
        return grid
    grid = grid.copy()
    for (r, c), (rows, cols) in goals:
        grid[r:r + rows, c:c + cols] = 1.0
    return grid


def plan_place(grid: NDArray[np.float64], config: ScenarioConfig | PlaceContext, held: HeldItem, *,
               box_in_robot: NDArray[np.float64], camera_in_robot: NDArray[np.float64], excluded_goals: Goals = (),
               contact_map: tuple[NDArray[np.float64], float] | None = None,
               heights: NDArray[np.float64] | None = None) -> tuple[NDArray[np.float64], PlacePlan | None]:
    """(the grid planned on, the plan) for the ``held`` item; the plan is None when no subgrid is free
    for it in any orientation. ``config``: the scenario's, or its :class:`PlaceContext` built once.
    ``contact_map``: (heights [m], their cells' size [m]) over the inner floor, finer than the grid (the
    box's height map, :func:`cobot_fill.perception.heightmap.contact_heights`): where the slide should leave
    the item is found on it (the grid's cells place a neighbour's side only to half a cell, and know
    nothing of its height, which says whether the finger plates meet it), else on the grid. ``heights``:
    the box's fused height map on the grid's cells [m] (a box filled in layers, ``task.max_layers`` > 1):
    the item goes on the lowest layer with a supported goal (:func:`~cobot_fill.strategy.layers.plan_on_layers`)."""
    context = config if isinstance(config, PlaceContext) else PlaceContext.of(config)
    grid, chosen = _alg1(grid, context, held, excluded_goals, heights)
    if chosen is None:
        return grid, None
    if context.peg_in_hole:  # the baseline: straight down at the goal (where the item may stand: no slide to check)
        chosen = replace(chosen, placement=chosen.placement.dropped_at_goal(), slide=None)
    placement = chosen.placement
    targets = placement_in_robot_frame(placement, box_in_camera=BoxGeometry.box_in_frame(camera_in_robot, box_in_robot),
                                       camera_in_robot=camera_in_robot)
    grip = _grip_of(grid, context, held, chosen)
    shift_b = _put_down_shift(grid, context, grip, chosen)
    seat = seat_direction_in_box(grid, placement) if context.seat and not context.peg_in_hole else None
    rotation = hand_rotation(BoxGeometry.rotate_to_robot(grip.axis_b, box_in_robot))
    shift_b, expected, surface = _expected(grid, contact_map, context, grip, chosen, shift_b, seat)
    put_down = _shifted(placement, shift_b)
    expected, bounded = within_standing(expected, put_down.direction, chosen.slide, placement.goal_xy,
                                         context.goal_reach_m)
    # The start target moved as the put-down point was: the clearance, the plates inside the walls, across u.
    start = targets.start_position + BoxGeometry.rotate_to_robot(shift_b, box_in_robot)
    targets = replace(targets, start_position=start)
    to_expected = np.array([expected[0] - put_down.start_xy[0], expected[1] - put_down.start_xy[1], 0.0])
    expected_tcp = targets.start_position + BoxGeometry.rotate_to_robot(to_expected, box_in_robot)
    push = gap_push_in_box(grid, context.resolution_m, context.box.size_xy, expected, grip.extent, grip.axis_b) \
        if grip.carton and not context.carton_plates and not context.peg_in_hole and not held.rolls else None
    return grid, PlacePlan(placement, targets, rotation, seat, grid, expected, surface, expected_tcp, chosen.layer,
                           chosen.layer_m, bounded, push)


#: How far inside the placement tolerance a plan's expected end must stay [m]: a carton expected 13 mm off
#: its goal settled 15.2 mm off (the tolerance 15 mm).
REACH_MARGIN_M = 0.005
#: A grid cell below this occupancy is free (Alg. 1's threshold).
FREE_BELOW = 0.2
#: How many goals :func:`plan_reachable_place` tries before it takes a plan as it is: with
#: ``additions.retarget_goals`` (the nearest), and without (the first).
REACH_TRIES = 8
REACH_TRIES_WITHOUT_RETARGET = 4


def plan_reachable_place(grid: NDArray[np.float64], context: PlaceContext, held: HeldItem, *,
                         excluded_goals: Goals = (), **kwargs) -> tuple[NDArray[np.float64], PlacePlan | None]:
    """:func:`plan_place`, passing over goals the plan itself says the item will not reach: where the item
    would end (its slide bounded at the edge of where it may stand, or a finger plate stopped on a
    neighbour, before the goal) farther than ``task.placement_tolerance_m`` less :data:`REACH_MARGIN_M` from
    the goal's centre, the goal is excluded and Alg. 1 asked again. With ``additions.retarget_goals``: a
    plan expected to end in a free subgrid takes it as its goal (:func:`_goal_reached`), up to
    :data:`REACH_TRIES` goals are tried, and when none is reached the plan that comes nearest its goal is
    kept (four tries were too few for the scored rule, whose next best goals are often beside the one passed
    over); without, :data:`REACH_TRIES_WITHOUT_RETARGET` and the first plan. With it on one layer, too, a
    goal whose put-down lands on a neighbour (:func:`~cobot_fill.task.clearances.lands_on_a_neighbour`) is passed
    over, and taken only
    when no other plan is found."""
    excluded = list(excluded_goals)
    retarget = context.retarget_goals
    nearest: tuple[float, tuple[NDArray[np.float64], PlacePlan | None]] | None = None
    on_a_neighbour = None  # the first plan whose start lands on a neighbour, passed over (ON_A_NEIGHBOUR_M)
    for _ in range(REACH_TRIES if retarget else REACH_TRIES_WITHOUT_RETARGET):
        planned = plan_place(grid, context, held, excluded_goals=tuple(excluded), **kwargs)
        plan = planned[1]
        if plan is None:
            break
        if retarget and context.layering is None and lands_on_a_neighbour(plan, held, kwargs.get("contact_map"),
                                                                          kwargs["box_in_robot"]):
            on_a_neighbour = on_a_neighbour or planned
            excluded.append((plan.placement.goal_cell, plan.placement.size_rc))
            continue
        off = math.dist(plan.expected_xy_b, plan.placement.goal_xy)
        if off <= context.goal_tolerance_m - REACH_MARGIN_M:
            return planned
        reached = _goal_reached(planned[0], context, plan) if retarget else None
        if reached is not None:
            return planned[0], reached
        if nearest is None or (retarget and off < nearest[0]):
            nearest = (off, planned)
        excluded.append((plan.placement.goal_cell, plan.placement.size_rc))
    if nearest is not None:
        return nearest[1]
    return planned if on_a_neighbour is None else on_a_neighbour



def _goal_reached(grid: NDArray[np.float64], context: PlaceContext, plan: PlacePlan) -> PlacePlan | None:
    """On one layer, a plan whose slide is expected to end away from its goal, in a free subgrid: the plan
    with that subgrid as its goal (the subgrid position nearest the expected end, empty on the grid planned
    on, the end within the tolerance less :data:`REACH_MARGIN_M` of its centre); else None. The grid's
    cells place a neighbour's side only to half a cell: a carton planned beside one slid on 4 cm further to
    its real contact, a good place the judge called a failure against the goal the grid had given."""
    if plan.layer != 0 or context.layering is not None:
        return None
    (size_r, size_c), res = plan.placement.size_rc, context.resolution_m
    r = round(plan.expected_xy_b[1] / res - size_r / 2)
    c = round(plan.expected_xy_b[0] / res - size_c / 2)
    if not (0 <= r <= grid.shape[0] - size_r and 0 <= c <= grid.shape[1] - size_c):
        return None
    if not np.all(grid[r:r + size_r, c:c + size_c] < FREE_BELOW):
        return None
    centre = ((c + size_c / 2) * res, (r + size_r / 2) * res)
    if math.dist(plan.expected_xy_b, centre) > context.goal_tolerance_m - REACH_MARGIN_M:
        return None
    return replace(plan, placement=replace(plan.placement, goal_cell=(r, c), goal_xy=centre))


def _shifted(placement: Placement, shift_b: NDArray[np.float64]) -> Placement:
    """Where the item is put down: ``placement`` with its start moved by ``shift_b`` (in B [m])."""
    return replace(placement, start_xy=(placement.start_xy[0] + float(shift_b[0]),
                                        placement.start_xy[1] + float(shift_b[1])))


def _grip_of(grid: NDArray[np.float64], context: PlaceContext, held: HeldItem, chosen: _Chosen) -> _Grip:
    """The held item at the chosen placement: a carton's extent at its yaw and its fingers across its
    width; a cylinder's fingers along a box diagonal (:func:`~cobot_fill.strategy.grid_geometry.finger_axis_in_box`)."""
    placement = chosen.placement
    axis_b = (held.finger_axis(placement.yaw_rad) if held.is_carton
              else finger_axis_in_box(grid, context.resolution_m, placement))
    extent = (held.length_m, held.length_m)
    if held.is_carton:
        extent = (held.length_m, held.width_m) if placement.yaw_rad == 0.0 else (held.width_m, held.length_m)
    fingertips_up = held.height_m - context.grasp_depth_m(held)  # the plates' bottom edge over the item's
    return _Grip(held.is_carton, extent, axis_b, chosen.layer, chosen.layer_m, fingertips_up,
                 chosen.layer_m + fingertips_up > context.box.wall_height_m)


def _put_down_shift(grid: NDArray[np.float64], context: PlaceContext, grip: _Grip, chosen: _Chosen
                    ) -> NDArray[np.float64]:
    """How far the put-down point moves from the start subgrid's centre (3-vector in B [m]): the start
    clearance (``additions.start_clearance``; a carton's only across u, none that would take the item off
    where it may stand), and below the wall tops the finger plates brought inside the walls."""
    placement, slide = chosen.placement, chosen.slide
    shift_b = np.zeros(3)
    if context.start_clearance_m is not None:  # peg-in-hole too: its put-down point keeps the same margin
        shift_b = start_clearance_shift(grid, _swept(placement) if grip.carton else placement, context.resolution_m,
                                        context.start_clearance_m, context.box.size_xy)
        if grip.carton and placement.direction is not None:  # only across u: the slide goes along it
            u = np.array([*placement.direction, 0.0])
            shift_b = shift_b - float(shift_b @ u) * u
        if slide is not None and not _stands_shifted(slide, placement, shift_b):
            shift_b = np.zeros(3)  # it would take the item off where it may stand (a layer's gap, a stack's side)
    if not grip.plates_clear_walls:
        # Below the wall tops the finger plates must be put down inside the box, not on a wall's top.
        inside = plates_inside_walls(np.array([placement.start_xy[0] + shift_b[0], placement.start_xy[1] + shift_b[1]]),
                                     grip.axis_b, grip.reach_m, FINGER_PLATE_M, FINGER_HALF_WIDTH_M,
                                     context.box.size_xy, PLATES_OFF_WALLS_M)
        if inside is not None:
            shift_b = shift_b + [*inside, 0.0]
    return shift_b


def _expected(grid: NDArray[np.float64], contact_map: tuple[NDArray[np.float64], float] | None, context: PlaceContext,
              grip: _Grip, chosen: _Chosen, shift_b: NDArray[np.float64], seat: NDArray[np.float64] | None
              ) -> tuple[NDArray[np.float64], tuple[float, float], float]:
    """(the put-down shift, where the slide should leave the item's centre, the surface under the put-down
    [m]): on the contact map when there is one, else on the grid (surface 0)."""
    if contact_map is None:
        return shift_b, _expected_on_grid(grid, context, grip, _shifted(chosen.placement, shift_b), seat), 0.0
    return _expected_on_contacts(contact_map, context, grip, chosen, shift_b, seat)


def _expected_on_grid(grid: NDArray[np.float64], context: PlaceContext, grip: _Grip, put_down: Placement,
                      seat: NDArray[np.float64] | None) -> tuple[float, float]:
    """Where the slide (and the seat) should leave the item's centre, on the grid (in B [m])."""
    plates = dict(plate_axis=1 if put_down.yaw_rad == 0.0 else 0, plate_m=FINGER_PLATE_M) if grip.carton else {}
    return expected_center_in_box(grid, put_down, context.resolution_m, grip.extent, seat_b=seat,
                                  box_size_m=context.box.size_xy, circle=not grip.carton,
                                  seat_max_travel_m=context.seat_max_travel_m, **plates)


@dataclass(frozen=True)
class _Contacts:
    """The contact map as a slide on it meets what stands: heights [m] on cells of ``cell_m`` [m], what
    stands higher than ``floor_above_m`` [m], and the slide's other arguments
    (:func:`~cobot_fill.strategy.grid_geometry.expected_center_on_heights`)."""

    heights: NDArray[np.float64]
    cell_m: float
    floor_above_m: float
    extent: tuple[float, float]
    slide: dict[str, object]

    def expected_from(self, start: Placement) -> tuple[float, float]:
        """Where the slide from ``start`` (and the seat) leave the item's centre (in B [m])."""
        return expected_center_on_heights(self.heights, self.cell_m, start, self.extent, step_m=self.cell_m / 2,
                                          floor_above_m=self.floor_above_m, **self.slide)


def _expected_on_contacts(contact_map: tuple[NDArray[np.float64], float], context: PlaceContext, grip: _Grip,
                          chosen: _Chosen, shift_b: NDArray[np.float64], seat: NDArray[np.float64] | None
                          ) -> tuple[NDArray[np.float64], tuple[float, float], float]:
    """(the put-down shift, where the slide should leave the item's centre, the highest surface under the
    item or its plates where it is put down [m]) on the contact map, finer than the grid."""
    heights, cell = contact_map
    # A carton with its plates, against what stands unshrunk (flat sides meet square); a cylinder alone
    # (its plates stand into the gaps along a diagonal), brushing past a corner it overlaps by a cell.
    shape = (dict(finger_axis=grip.axis_b, plate_m=FINGER_PLATE_M, plate_half_width_m=FINGER_HALF_WIDTH_M,
                  plate_bottom_m=grip.layer_m + grip.fingertips_up_m, graze_cells=0,
                  plates_clear_walls=grip.plates_clear_walls)
             if grip.carton else dict(circle=True, graze_cells=1))
    # On a layer the item meets what stands above the layer's surface.
    floor_above = grip.layer_m + (context.support_tolerance_m if grip.layer else STANDS_ABOVE_M)
    contacts = _Contacts(heights, cell, floor_above, grip.extent,
                         dict(seat_b=seat, box_size_m=context.box.size_xy,
                              seat_max_travel_m=context.seat_max_travel_m, **shape))
    put_down = _shifted(chosen.placement, shift_b)
    expected = contacts.expected_from(put_down)
    if context.layering is not None and not grip.carton and put_down.direction is not None:
        shift_b, expected = _across_u(contacts, chosen, shift_b, expected)
        put_down = _shifted(chosen.placement, shift_b)
    # What the item, or a finger plate, would land on: a plate's bottom edge meets a neighbour's top
    # when the item is that much lower. The plates are taken a map cell larger all round: a
    # neighbour's edge cells hold its side's points, lower than its top.
    plates = plate_points(grip.axis_b, grip.reach_m, FINGER_PLATE_M + cell, FINGER_HALF_WIDTH_M + cell, cell / 2)
    surface = max(surface_under(heights, cell, put_down.start_xy, grip.extent, circle=not grip.carton),
                  surface_under_plates(heights, cell, put_down.start_xy, plates) - grip.fingertips_up_m)
    return shift_b, expected, surface


def _across_u(contacts: _Contacts, chosen: _Chosen, shift_b: NDArray[np.float64], expected: tuple[float, float]
              ) -> tuple[NDArray[np.float64], tuple[float, float]]:
    """(the shift, where the slide leaves the item) with a cylinder in a layered box put down a little to
    either side across u where that brings it nearer its goal subgrid's centre: below the wall tops its
    diagonal plates keep it 2 mm off a wall, and the next one slid past it along its row's 6-cell pitch
    rides up its side."""
    placement, slide = chosen.placement, chosen.slide
    put_down = _shifted(placement, shift_b)
    across = np.array([-put_down.direction[1], put_down.direction[0]])
    best = (math.dist(expected, placement.goal_xy), 0.0)
    for offset in ACROSS_OFFSETS_M:
        xy = np.asarray(put_down.start_xy) + offset * across
        if surface_under(contacts.heights, contacts.cell_m, tuple(xy), contacts.extent, circle=True) > (
                contacts.floor_above_m):
            continue  # it would land on something there
        if slide is not None and not _stands_shifted(slide, placement, shift_b + [*(offset * across), 0.0]):
            continue  # or off where it may stand
        moved = contacts.expected_from(replace(put_down, start_xy=(float(xy[0]), float(xy[1]))))
        if math.dist(moved, placement.goal_xy) < best[0] - ACROSS_GAIN_M:
            best, expected = (math.dist(moved, placement.goal_xy), offset), moved
    if best[1]:
        shift_b = shift_b + best[1] * np.array([*across, 0.0])
    return shift_b, expected


def _stands_shifted(slide: SupportedSlide, placement: Placement, shift_b: NDArray[np.float64]) -> bool:
    """Whether the put-down point and the slide's end, both moved by ``shift_b`` (in B [m]: the start
    clearance, a cylinder's offset across u), are still where the item may stand, at the grid's own
    precision (the subgrid position nearest to each: a shift under half a cell keeps the subgrid planned,
    and a carton's subgrid is half a cell larger than the carton all round)."""
    dx, dy = float(shift_b[0]), float(shift_b[1])
    return all(slide.stands_at((x + dx, y + dy), nearest=True) for x, y in (placement.start_xy, slide.end_xy))


def _alg1(grid: NDArray[np.float64], context: PlaceContext, held: HeldItem, excluded_goals: Goals,
          heights: NDArray[np.float64] | None) -> tuple[NDArray[np.float64], _Chosen | None]:
    """Alg. 1 for :func:`plan_place`: (the grid planned on, the choice or None), on the occupancy grid
    (goals given up occupied, one-cell gaps closed) or, in a box filled in layers, on the lowest surface
    with an admissible goal, the hand's body clear of the stacks
    (:func:`~cobot_fill.strategy.layers.plan_on_layers`)."""
    res = context.resolution_m
    grid = grid_without_goals(grid, excluded_goals)
    if context.close_gaps:
        grid = close_single_cell_gaps(grid)
    options = context.alg1_options()
    if heights is None or context.layering is None:
        margin = res / 2 if context.carton_margin_m is None else context.carton_margin_m
        room = (plate_room(grid, res, held.width_m, margin) if held.is_carton and not context.carton_plates
                and not held.rolls else None)
        placement = plan_with_rule(grid, res, context.footprint(held), admissible_for=room, **options)
        return grid, None if placement is None else _Chosen(placement)
    hand = HandOutline(franka.hand_bottom_over_item_bottom_m(held.height_m, context.grasp_depth_m(held)))
    on_layer = plan_on_layers(grid, heights, res, context.footprint(held), held.height_m, context.layering,
                              hand=hand, **options)
    if on_layer is None:
        return grid, None
    return on_layer.grid, _Chosen(on_layer.placement, on_layer.layer, on_layer.surface_m, on_layer.slide)


def _swept(placement: Placement) -> Placement:
    """The placement with its start subgrid grown to the rectangle the item sweeps from start to goal: a
    carton slid past a neighbour's corner must clear it all the way, not only where it is put down (the
    seat brings it back against the neighbour after the slide)."""
    (rg, cg), (rs, cs), (rows, cols) = placement.goal_cell, placement.start_cell, placement.size_rc
    corner = (min(rg, rs), min(cg, cs))
    size = (abs(rg - rs) + rows, abs(cg - cs) + cols)
    return replace(placement, start_cell=corner, size_rc=size)


def pick_in_box(item_xy: tuple[float, float], others_xy: Sequence[tuple[float, float]], *,
                box_in_robot: NDArray[np.float64], config: ScenarioConfig
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(item centre in R [m], hand rotation) to pick the item at ``item_xy`` in B out of the box, the
    fingers turned where they keep farthest from the other items (``others_xy``) and the walls."""
    kind = config.scene.items.item_kinds[0]  # the box's items are of the first kind
    axis_b = pick_finger_axis(item_xy, others_xy, kind.width_m / 2, BoxGeometry.from_config(config.scene.box).size_xy)
    position = BoxGeometry.to_robot(np.array([*item_xy, kind.height / 2]), box_in_robot)
    return position, hand_rotation(BoxGeometry.rotate_to_robot(axis_b, box_in_robot))


__all__ = ["REACH_TRIES", "REACH_TRIES_WITHOUT_RETARGET", "Goals", "PlaceContext", "PlacePlan", "grid_without_goals",
           "layering_of", "pick_in_box", "plan_place", "plan_reachable_place"]
