"""Grid geometry around a placement, in the box frame B (pure NumPy, no simulator): what borders the
start and the goal subgrids, where to seat an item after its slide, how to turn the hand's fingers so
that they stay clear of the neighbours and walls.

Grids are indexed as everywhere in :mod:`cobot_fill.strategy`: ``probabilities[r, c]``, rows along B's
y, columns along B's x, cell (0, 0) at B's origin corner. Vectors are 2-vectors (x, y) in B.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from cobot_fill.strategy.ideal import slide_until_contact
from cobot_fill.strategy.placement import Placement

#: On a height map, a cell something stands on is higher than this above the floor [m] (the occupancy
#: grid's floor band: floor noise and a dropped sliver stay below it).
STANDS_ABOVE_M = 0.012


def close_single_cell_gaps(probabilities: np.ndarray) -> np.ndarray:
    """``probabilities`` with every free cell whose two neighbours along its row, or along its column, are
    occupied (OP >= 0.5) read as occupied as the less certain of them.

    A cell half covered by an item's edge reads occupied or free by turns along the edge (``#.#.#``) as
    the pixels fall: a goal then seems blocked where the row is free and free where it is not. Closing
    the one-cell gaps loses no place an item could stand in: a footprint two or more cells long that
    holds the gap cell holds one of its neighbours too (items span at least two cells at any useful
    resolution).
    """
    p = np.asarray(probabilities, dtype=float)
    out = p.copy()
    occupied = p >= 0.5
    rows_gap = np.zeros_like(occupied)
    rows_gap[:, 1:-1] = ~occupied[:, 1:-1] & occupied[:, :-2] & occupied[:, 2:]
    out[:, 1:-1] = np.where(rows_gap[:, 1:-1], np.minimum(p[:, :-2], p[:, 2:]), out[:, 1:-1])
    cols_gap = np.zeros_like(occupied)
    cols_gap[1:-1, :] = ~occupied[1:-1, :] & occupied[:-2, :] & occupied[2:, :]
    out[1:-1, :] = np.where(cols_gap[1:-1, :], np.maximum(out[1:-1, :], np.minimum(p[:-2, :], p[2:, :])),
                            out[1:-1, :])
    return out


def start_clearance_shift(probabilities: np.ndarray, placement: Placement, resolution: float,
                          clearance_m: float, box_size_m: tuple[float, float]) -> np.ndarray:
    """A shift (3-vector in B) of ``clearance_m`` away from what borders the start subgrid: occupied cells
    on its ring, and walls where the grid's edge is the wall (the x = 0 and y = 0 sides always; the far
    sides only when the box is not wider than the grid by more than a millimetre). Zero when the ring is
    free; none along an axis bordered on both sides (a lane between a wall and a neighbour: moved off
    one, the item would land on the other's edge)."""
    size_r, size_c = placement.size_rc
    r, c = placement.start_cell
    rows, cols = probabilities.shape
    padded = np.pad(probabilities >= 0.5, 1, constant_values=False)
    padded[0, :] = padded[:, 0] = True  # the walls at y = 0 and x = 0
    padded[-1, :] = box_size_m[1] - rows * resolution < 1e-3
    padded[:, -1] = box_size_m[0] - cols * resolution < 1e-3
    block = padded[r:r + size_r + 2, c:c + size_c + 2].copy()
    block[1:-1, 1:-1] = False
    ys, xs = np.nonzero(block)
    if xs.size == 0:
        return np.zeros(3)
    away = np.array([(size_c + 1) / 2 - xs.mean(), (size_r + 1) / 2 - ys.mean()])
    if block[1:-1, 0].any() and block[1:-1, -1].any():
        away[0] = 0.0
    if block[0, 1:-1].any() and block[-1, 1:-1].any():
        away[1] = 0.0
    norm = float(np.linalg.norm(away))
    if norm < 1e-9:
        return np.zeros(3)
    shift = clearance_m * away / norm
    return np.array([shift[0], shift[1], 0.0])


def blocked_sides(probabilities: np.ndarray, placement: Placement, *, occupied_fraction: float = 0.3
                  ) -> tuple[bool, bool, bool, bool]:
    """Which sides of the goal subgrid are blocked — (-x, +x, -y, +y) in B: the grid's edge (a wall,
    with whatever slack the box has past the grid) or a ring column/row at least ``occupied_fraction``
    occupied (OP >= 0.5)."""
    size_r, size_c = placement.size_rc
    r, c = placement.goal_cell
    # The ring of the goal subgrid, the grid's edge counting as occupied (a wall).
    ring = np.pad(probabilities >= 0.5, 1, constant_values=True)[r:r + size_r + 2, c:c + size_c + 2]
    return tuple(bool(side.mean() >= occupied_fraction)
                 for side in (ring[1:-1, 0], ring[1:-1, -1], ring[0, 1:-1], ring[-1, 1:-1]))


def seat_direction_in_box(probabilities: np.ndarray, placement: Placement) -> np.ndarray | None:
    """Where to seat the item after the slide, in B (unit 2-vector; None: nowhere): on each axis of B
    that u does not move along (both when start = goal), towards the goal's blocked side when only one
    of the two is blocked.

    Done after the slide, not mixed into it: pressed across u while sliding past a row of round
    neighbours, the item would drop into the groove between two of them and stop there."""
    u = np.zeros(2) if placement.direction is None else np.array(placement.direction, dtype=float)
    left, right, low, high = blocked_sides(probabilities, placement)
    seat = np.array([float(right and not left) - float(left and not right),
                     float(high and not low) - float(low and not high)])
    seat[np.abs(u) > 1e-9] = 0.0
    norm = float(np.linalg.norm(seat))
    return None if norm < 1e-9 else seat / norm


def expected_center_in_box(probabilities: np.ndarray, placement: Placement, resolution: float,
                           extent_xy_m: tuple[float, float], *, seat_b: np.ndarray | None,
                           box_size_m: tuple[float, float], plate_axis: int | None = None,
                           plate_m: float = 0.0, circle: bool = False,
                           step_m: float | None = None, seat_max_travel_m: float = 10.0) -> tuple[float, float]:
    """Where the slide and the seat should leave the centre of an item of (x, y) extent ``extent_xy_m``
    (in B [m]; ``circle``: a disc of that diameter): the item, with a finger plate of ``plate_m`` on either
    side across ``plate_axis`` (0: x, 1: y; None: no plates), slid on the grid from the start along u
    with per-axis stops and then along the seat direction
    (:func:`~cobot_fill.strategy.ideal.slide_until_contact`; cells at OP >= 0.5 block). Where it ends
    against the grid's edge on an axis, it stands at the wall itself: the plates pass over the walls'
    tops, and the box may be up to a cell longer than the grid. ``step_m``: the slide's search step
    (default: a tenth of a cell); ``seat_max_travel_m``: the seat goes no further than this (the seating
    move's own bound, ``planning.seat_max_travel_m``)."""
    rows, cols = probabilities.shape
    blocked = np.where(probabilities >= 0.5, 1.0, 0.0)
    sliding = [extent_xy_m[0], extent_xy_m[1]]
    if plate_axis is not None:
        sliding[plate_axis] += 2 * plate_m
    size = sliding[0] if circle else tuple(sliding)
    shape = "circle" if circle else "rectangle"
    center = slide_until_contact(blocked, resolution, placement.start_xy, placement.direction, size,
                                 free_below=0.5, shape=shape, step_m=step_m)
    if seat_b is not None:
        center = slide_until_contact(blocked, resolution, center, tuple(float(v) for v in seat_b), size,
                                     free_below=0.5, shape=shape, step_m=step_m, max_travel_m=seat_max_travel_m)
    return _at_walls(center, (sliding[0] / 2, sliding[1] / 2), extent_xy_m, (cols, rows), resolution, box_size_m)


def _at_walls(center: tuple[float, float], half_sliding: tuple[float, float], extent_xy_m: tuple[float, float],
              cells_xy: tuple[int, int], resolution: float, box_size_m: tuple[float, float]) -> tuple[float, float]:
    """``center`` with each axis on which the slid outline (``half_sliding`` about it) ends at the map's
    edge moved to where the item's own side (``extent_xy_m``) meets the wall: the plates pass over the
    walls' tops, and the box may be up to a cell longer than the map."""
    result = list(center)
    for axis, count in ((0, cells_xy[0]), (1, cells_xy[1])):
        half = extent_xy_m[axis] / 2
        if result[axis] - half_sliding[axis] <= 1e-6:
            result[axis] = half
        elif result[axis] + half_sliding[axis] >= count * resolution - 1e-6:
            result[axis] = box_size_m[axis] - half
    return (float(result[0]), float(result[1]))


def plate_reach_m(finger_axis: np.ndarray, extent_xy_m: tuple[float, float], *, circle: bool = False) -> float:
    """How far from the item's centre its finger plates begin along ``finger_axis``: a disc's radius, or
    an axis-aligned rectangle's half extent along that axis."""
    if circle:
        return extent_xy_m[0] / 2
    axis = np.asarray(finger_axis, dtype=float) / np.linalg.norm(finger_axis)
    return float(abs(axis[0]) * extent_xy_m[0] + abs(axis[1]) * extent_xy_m[1]) / 2


def expected_center_on_heights(heights: np.ndarray, resolution: float, placement: Placement,
                               extent_xy_m: tuple[float, float], *, seat_b: np.ndarray | None,
                               box_size_m: tuple[float, float], circle: bool = False,
                               finger_axis: np.ndarray | None = None, plate_m: float = 0.0,
                               plate_half_width_m: float = 0.0, plate_bottom_m: float = 0.0,
                               floor_above_m: float = STANDS_ABOVE_M, graze_cells: int = 1,
                               step_m: float | None = None, seat_max_travel_m: float = 10.0,
                               plates_clear_walls: bool = True) -> tuple[float, float]:
    """:func:`expected_center_in_box` on a height map of the box (heights [m] above its floor on cells of
    ``resolution``, finer than the grid; 0 where nothing was seen): the item collides with the cells higher
    than ``floor_above_m``, and the hand's finger plates — ``plate_m`` thick along ``finger_axis`` (a unit
    2-vector in B; None: no plates) on either side of the item, ``2 * plate_half_width_m`` wide across it
    — with the cells higher than their bottom edge (``plate_bottom_m``): a plate passes over a lower
    neighbour as over the walls' tops (``plates_clear_walls``; False: the plates' bottom edge is below
    the wall tops, as in a box filled in layers, and a plate meets a wall).

    What stands is shrunk by ``graze_cells`` cells all round (an erosion) before the item meets it: a map
    cell reads taken when any point in it stands, so an outline reads up to a cell large, and an item slid
    past a neighbour's corner that it overlaps by a millimetre or two brushes past it rather than stopping
    (a 7 cm cylinder planned tangent to a carton's side ran on 32 mm past where a contact on the map's
    own outline had it stop)."""
    rows, cols = heights.shape
    blocked = _eroded(heights > floor_above_m, graze_cells)
    tall = _eroded(heights > plate_bottom_m, graze_cells)
    half = (extent_xy_m[0] / 2, extent_xy_m[1] / 2)
    eps = 1e-6
    plates = np.zeros((0, 2))
    if finger_axis is not None and plate_m > 0.0:
        plates = plate_points(finger_axis, plate_reach_m(finger_axis, extent_xy_m, circle=circle), plate_m,
                              plate_half_width_m, resolution / 2)

    def any_in(mask: np.ndarray, x0: float, x1: float, y0: float, y1: float) -> bool:
        c0, c1 = max(int(math.floor(x0 / resolution + eps)), 0), min(int(math.ceil(x1 / resolution - eps)), cols)
        r0, r1 = max(int(math.floor(y0 / resolution + eps)), 0), min(int(math.ceil(y1 / resolution - eps)), rows)
        return c1 > c0 and r1 > r0 and bool(mask[r0:r1, c0:c1].any())

    def is_free(x: float, y: float) -> bool:
        if x < half[0] - 1e-9 or y < half[1] - 1e-9 or x > cols * resolution - half[0] + 1e-9 or (
                y > rows * resolution - half[1] + 1e-9):
            return False
        if circle:
            # The disc is free when no taken cell's centre lies within its radius plus half a cell.
            c, r = min(int(x / resolution), cols - 1), min(int(y / resolution), rows - 1)
            window = int(math.ceil(half[0] / resolution)) + 1
            r0, r1 = max(r - window, 0), min(r + window + 1, rows)
            c0, c1 = max(c - window, 0), min(c + window + 1, cols)
            ys, xs = np.nonzero(blocked[r0:r1, c0:c1])
            if len(ys) and bool(np.any(np.hypot((xs + c0 + 0.5) * resolution - x, (ys + r0 + 0.5) * resolution - y)
                                       < half[0] + 0.5 * resolution)):
                return False
        elif any_in(blocked, x - half[0], x + half[0], y - half[1], y + half[1]):
            return False
        if not len(plates):
            return True
        points = plates + (x, y)
        c = np.floor(points[:, 0] / resolution).astype(int)
        r = np.floor(points[:, 1] / resolution).astype(int)
        inside = (c >= 0) & (c < cols) & (r >= 0) & (r < rows)  # beyond the map: the walls
        if not plates_clear_walls and not inside.all():
            return False
        return not bool(tall[r[inside], c[inside]].any())

    shape = "circle" if circle else "rectangle"
    size = extent_xy_m[0] if circle else tuple(extent_xy_m)
    center = slide_until_contact(blocked, resolution, placement.start_xy, placement.direction, size, shape=shape,
                                 step_m=step_m, is_free=is_free)
    if seat_b is not None:
        center = slide_until_contact(blocked, resolution, center, tuple(float(v) for v in seat_b), size, shape=shape,
                                     step_m=step_m, is_free=is_free, max_travel_m=seat_max_travel_m)
    return _at_walls(center, half, extent_xy_m, (cols, rows), resolution, box_size_m)


def surface_under(heights: np.ndarray, resolution: float, center_xy: tuple[float, float],
                  extent_xy_m: tuple[float, float], *, circle: bool = False) -> float:
    """The highest point [m] of the height map under an item's outline at ``center_xy`` (a disc of
    ``extent_xy_m[0]`` or an axis-aligned rectangle: the cells whose centres it covers), 0 when nothing
    stands there (nothing over :data:`STANDS_ABOVE_M`). The map's outlines are not shrunk here: a
    neighbour's rim a millimetre or two under the outline is what the item would land on."""
    rows, cols = heights.shape
    x, y = center_xy
    hx, hy = extent_xy_m[0] / 2, extent_xy_m[1] / 2
    c0, c1 = max(int(math.floor((x - hx) / resolution)), 0), min(int(math.ceil((x + hx) / resolution)), cols)
    r0, r1 = max(int(math.floor((y - hy) / resolution)), 0), min(int(math.ceil((y + hy) / resolution)), rows)
    if c1 <= c0 or r1 <= r0:
        return 0.0
    window = heights[r0:r1, c0:c1]
    xs = (np.arange(c0, c1) + 0.5) * resolution - x
    ys = (np.arange(r0, r1) + 0.5) * resolution - y
    if circle:
        under = np.hypot(xs[None, :], ys[:, None]) <= hx
    else:
        under = (np.abs(xs[None, :]) <= hx) & (np.abs(ys[:, None]) <= hy)
    standing = under & (window > STANDS_ABOVE_M)
    return float(window[standing].max()) if standing.any() else 0.0


def plate_points(finger_axis: np.ndarray, reach_m: float, plate_m: float, half_width_m: float,
                 spacing_m: float) -> np.ndarray:
    """Points (N x 2, relative to the item's centre) over the two finger plates: ``plate_m`` thick from
    ``reach_m`` out along ``finger_axis`` on either side, ``2 * half_width_m`` wide across it, at most
    ``spacing_m`` apart."""
    axis = np.asarray(finger_axis, dtype=float) / np.linalg.norm(finger_axis)
    across = np.array([-axis[1], axis[0]])
    n_along = max(int(math.ceil(plate_m / spacing_m)), 1) + 1
    n_across = max(int(math.ceil(2 * half_width_m / spacing_m)), 1) + 1
    a, b = np.meshgrid(np.linspace(reach_m, reach_m + plate_m, n_along),
                       np.linspace(-half_width_m, half_width_m, n_across))
    one = np.outer(a.ravel(), axis) + np.outer(b.ravel(), across)
    return np.vstack([one, -one])


def plates_inside_walls(center_xy: np.ndarray, finger_axis: np.ndarray, reach_m: float, plate_m: float,
                        half_width_m: float, box_size_m: tuple[float, float], margin_m: float) -> np.ndarray | None:
    """The shift (x, y) [m] that brings the finger plates (:func:`plate_points`'s outline) of an item at
    ``center_xy`` at least ``margin_m`` inside the walls of a box of ``box_size_m``; None when they already
    are. On an axis where both plates cannot fit, the item is centred."""
    axis = np.asarray(finger_axis, dtype=float) / np.linalg.norm(finger_axis)
    across = np.array([-axis[1], axis[0]])
    # The plates' extent about the item's centre, per box axis: the far corners of either plate.
    extent = np.abs(axis) * (reach_m + plate_m) + np.abs(across) * half_width_m
    shift = np.zeros(2)
    for k in range(2):
        low, high = extent[k] + margin_m, box_size_m[k] - extent[k] - margin_m
        target = box_size_m[k] / 2 if low > high else min(max(float(center_xy[k]), low), high)
        shift[k] = target - float(center_xy[k])
    return None if not np.any(np.abs(shift) > 1e-9) else shift


def surface_under_plates(heights: np.ndarray, resolution: float, center_xy: tuple[float, float],
                         points: np.ndarray) -> float:
    """The highest point [m] of the height map under the plates' ``points`` (:func:`plate_points`) about
    ``center_xy``, 0 when nothing stands there (beyond the map: the walls' tops, which the fingertips clear)."""
    rows, cols = heights.shape
    xy = points + np.asarray(center_xy, dtype=float)
    c = np.floor(xy[:, 0] / resolution).astype(int)
    r = np.floor(xy[:, 1] / resolution).astype(int)
    inside = (c >= 0) & (c < cols) & (r >= 0) & (r < rows)
    under = heights[r[inside], c[inside]]
    under = under[under > STANDS_ABOVE_M]
    return float(under.max()) if len(under) else 0.0


def _eroded(mask: np.ndarray, cells: int) -> np.ndarray:
    """``mask`` eroded by a square of ``2 cells + 1`` (cells beyond the map count as set: the walls)."""
    if cells <= 0:
        return mask.copy()
    return ndimage.binary_erosion(mask, structure=np.ones((3, 3), dtype=bool), iterations=cells, border_value=1)


def finger_axis_in_box(probabilities: np.ndarray, resolution: float, placement: Placement) -> np.ndarray:
    """The finger axis (unit 2-vector in B) for placing an item: one of the box diagonals, the one most
    perpendicular to the direction from the goal to its occupied surroundings.

    The finger pads stand out of the held item by their thickness at the height of the other items'
    tops. Along a box diagonal they point into the gaps between the four axis neighbours; of the two
    diagonals, the one across the neighbours' side keeps the pads clear of them while the item slides
    in (in a row-by-row fill the neighbours are to the left and below: the fingers go along (1, -1)).
    """
    size_r, size_c = placement.size_rc
    r, c = placement.goal_cell
    rows, cols = probabilities.shape
    r0, r1, c0, c1 = max(r - size_r, 0), min(r + 2 * size_r, rows), max(c - size_c, 0), min(c + 2 * size_c, cols)
    window = probabilities[r0:r1, c0:c1] >= 0.5
    pull = np.zeros(2)
    if window.any():
        ys, xs = np.nonzero(window)
        pull = np.array([(xs + c0 + 0.5).mean() * resolution - placement.goal_xy[0],
                         (ys + r0 + 0.5).mean() * resolution - placement.goal_xy[1]])
    # Walls pull too: a goal against a wall has its neighbour there.
    width, height = cols * resolution, rows * resolution
    gx, gy = placement.goal_xy
    pull += np.array([(gx < size_c * resolution) * -1.0 + (gx > width - size_c * resolution) * 1.0,
                      (gy < size_r * resolution) * -1.0 + (gy > height - size_r * resolution) * 1.0]) * 0.01
    diagonals = (np.array([1.0, -1.0]) / math.sqrt(2), np.array([1.0, 1.0]) / math.sqrt(2))
    if not pull.any():
        return diagonals[0]
    return min(diagonals, key=lambda d: abs(float(d @ pull)))


#: The open Franka Hand seen from above: the outer faces of its finger pads this far from the TCP along
#: the finger axis, the pads this wide across it [m].
PAD_OUTER_M = 0.046
PAD_HALF_WIDTH_M = 0.011


def pick_finger_axis(item_xy: tuple[float, float], others_xy, radius_m: float, inner_size_m: tuple[float, float],
                     *, steps: int = 12) -> np.ndarray:
    """The finger axis (unit 2-vector in B) for picking the item at ``item_xy`` out of the box: of
    ``steps`` directions over 180 deg, the one whose open finger pads keep farthest from the other items
    (``others_xy``, centres) and the walls (:func:`pick_clearance_m`)."""
    best, best_clearance = np.array([1.0, 0.0]), -math.inf
    for k in range(steps):
        angle = math.pi * k / steps
        axis = np.array([math.cos(angle), math.sin(angle)])
        clearance = pick_clearance_m(item_xy, axis, others_xy, radius_m, inner_size_m)
        if clearance > best_clearance + 1e-9:
            best, best_clearance = axis, clearance
    return best


def pick_clearance_m(item_xy: tuple[float, float], axis: np.ndarray, others_xy, radius_m: float,
                     inner_size_m: tuple[float, float]) -> float:
    """How far the open finger pads (:data:`PAD_OUTER_M`, :data:`PAD_HALF_WIDTH_M`) of a hand over the item at
    ``item_xy`` with its fingers along ``axis`` (in B) keep from the walls of a box of ``inner_size_m`` and from
    the other items (``others_xy``, centres, each ``radius_m`` round) [m]; negative: a pad would land on one."""
    length, width = inner_size_m
    center = np.asarray(item_xy, dtype=float)
    axis = np.asarray(axis, dtype=float)
    across = np.array([-axis[1], axis[0]])
    pads = np.array([center + sign * PAD_OUTER_M * axis + side * PAD_HALF_WIDTH_M * across
                     for sign in (-1.0, 1.0) for side in (-1.0, 0.0, 1.0)])
    clearance = float(min(pads[:, 0].min(), (length - pads[:, 0]).min(), pads[:, 1].min(),
                          (width - pads[:, 1]).min()))
    others = np.asarray(others_xy, dtype=float).reshape(-1, 2)
    if len(others):
        distances = np.linalg.norm(pads[:, None, :] - others[None, :, :], axis=2) - radius_m
        clearance = min(clearance, float(distances.min()))
    return clearance


__all__ = ["PAD_HALF_WIDTH_M", "PAD_OUTER_M", "STANDS_ABOVE_M", "blocked_sides", "close_single_cell_gaps",
           "expected_center_in_box", "expected_center_on_heights", "finger_axis_in_box", "pick_clearance_m",
           "pick_finger_axis", "plate_points", "plate_reach_m", "seat_direction_in_box", "start_clearance_shift",
           "surface_under", "surface_under_plates"]
