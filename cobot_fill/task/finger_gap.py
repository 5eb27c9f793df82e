"""Closing the finger plate's gap (``additions.close_finger_gap``, ``docs/strategy.md``, "Rules").

A carton is held across its width, a 5 mm finger plate on each long side. Slid or seated across its width
into a neighbour or a wall, the leading plate stays between them: the carton is let go 5 mm off its
contact, and every row keeps that gap. After the release the hand closes the gap:

1. it rises until the fingertips are :data:`CLEAR_TOP_M` over the carton's top, and closes the fingers
   (two plates back to back: a paddle :data:`PADDLE_M` thick along the finger axis);
2. it moves across to the carton's far side, the paddle :data:`PADDLE_CLEARANCE_M` off the carton's face,
   and goes back down to the height it let go at;
3. a contact-detection move along the push (``planning.seat_threshold_n`` at ``planning.seat_speed_m_per_s``,
   at most the clearance, the plate and :data:`PUSH_SLACK_M`) pushes the carton until it meets the
   neighbour or the wall (a 0.2 kg carton takes about 1 N to push, under the threshold). No contact is not
   a failure: the carton stays where it is;
4. the paddle backs :data:`BACK_OFF_M` off the carton's face, and the retreat lifts it (pressed between
   the paddle and its neighbour, the carton would rise with the paddle and fall back 18 mm off).

The plan (:func:`gap_push_in_box`) pushes only where there is a gap to close and room to do it: on the
item's side along the finger axis that the grid shows blocked within the plate's reach (an item's cells,
or a wall), the other side free for the paddle, inside the box; else None (the carton keeps its gap).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from cobot_fill.planning import MotionOutcome, contact_motion_from_config
from cobot_fill.strategy import subgrid_shape, subgrid_size
from cobot_fill.task.held_item import FINGER_PLATE_M
from cobot_fill.task.primitives import PrimitiveResult, move_to, relax
from cobot_fill.task.runner import CellRunner

#: The closed fingers along the finger axis: two plates back to back [m].
PADDLE_M = 2 * FINGER_PLATE_M
#: How far off the carton's face the paddle goes down [m].
PADDLE_CLEARANCE_M = 0.006
#: How far over the carton's top the fingertips rise before they move across [m].
CLEAR_TOP_M = 0.01
#: The push's travel beyond the clearance and the plate [m].
PUSH_SLACK_M = 0.008
#: How far the paddle backs off the carton's face before it rises [m].
BACK_OFF_M = 0.004
#: A cell at this occupancy or more holds something.
BLOCKED_AT = 0.5


def _strip_blocked(grid: NDArray[np.float64], resolution: float, box_size: tuple[float, float], lo: NDArray,
                   hi: NDArray) -> bool:
    """Whether the axis-aligned rectangle [lo, hi] (in B [m]) holds something: a cell at
    :data:`BLOCKED_AT` or more under it, or a part of it outside the box's floor (a wall)."""
    if lo[0] < -1e-9 or lo[1] < -1e-9 or hi[0] > box_size[0] + 1e-9 or hi[1] > box_size[1] + 1e-9:
        return True
    c0, c1 = int(math.floor(lo[0] / resolution + 1e-6)), int(math.ceil(hi[0] / resolution - 1e-6))
    r0, r1 = int(math.floor(lo[1] / resolution + 1e-6)), int(math.ceil(hi[1] / resolution - 1e-6))
    cells = grid[max(r0, 0):max(r1, r0 + 1), max(c0, 0):max(c1, c0 + 1)]
    return bool(cells.size) and float(cells.max()) >= BLOCKED_AT


def gap_push_in_box(grid: NDArray[np.float64], resolution: float, box_size: tuple[float, float],
                    end_xy: tuple[float, float], extent: tuple[float, float],
                    axis_b: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """The push that closes the plate's gap of a carton expected to end at ``end_xy`` (in B [m]), of
    (x, y) ``extent`` [m], its finger axis ``axis_b`` along B's x or y: the unit 2-vector in B towards its
    blocked side, or None (the module docstring). ``grid``: the occupancy the plan was made on (rows
    along y)."""
    axis = np.asarray(axis_b, dtype=float)
    k = int(np.argmax(np.abs(axis)))  # the finger axis: B's x (0) or y (1)
    half = np.asarray(extent, dtype=float) / 2
    centre = np.asarray(end_xy, dtype=float)
    lo_item, hi_item = centre - half, centre + half
    inset = np.zeros(2)
    inset[1 - k] = min(resolution / 2, half[1 - k] / 2)  # across: the carton's own span, a half cell in

    def side(sign: float, depth: float) -> tuple[NDArray, NDArray]:
        lo, hi = lo_item + inset, hi_item - inset
        if sign > 0:
            lo[k], hi[k] = hi_item[k], hi_item[k] + depth
        else:
            lo[k], hi[k] = lo_item[k] - depth, lo_item[k]
        return lo, hi

    reach = FINGER_PLATE_M + resolution / 2  # a neighbour this near: the plate stood between
    room = PADDLE_CLEARANCE_M + PADDLE_M + 0.002
    for sign in (-1.0, 1.0):
        if _strip_blocked(grid, resolution, box_size, *side(sign, reach)) and not _strip_blocked(
                grid, resolution, box_size, *side(-sign, room)):
            push = np.zeros(2)
            push[k] = sign
            return push
    return None


def plate_room(grid: NDArray[np.float64], resolution: float, width_m: float, margin_m: float, *,
               free_below: float = 0.2) -> Callable[[tuple[float, float]], NDArray[np.bool_]]:
    """Where a carton planned without its plates still has room for them while it is put down and slid:
    for the planning footprint's (x, y) extent at an orientation, the subgrid positions whose lane across
    the width, the finger axis, is free for the carton and both plates (``width_m`` + 2 plates, in whole
    cells, over a window that covers the subgrid). Between two neighbours the plates would catch on them:
    a carton whose lane is its own width plus 1 mm each side stopped 13 cm short of its goal."""
    blocked = ~(np.asarray(grid, dtype=float) < free_below)

    def admissible(size: tuple[float, float]) -> NDArray[np.bool_]:
        size_r, size_c = subgrid_shape(size, resolution)
        across_rows = abs(size[1] - (width_m + 2 * margin_m)) < 1e-9  # the width along B's y: fingers along y
        plated = subgrid_size(width_m + 2 * FINGER_PLATE_M, resolution)
        room_r, room_c = (max(plated, size_r), size_c) if across_rows else (size_r, max(plated, size_c))
        n_r, n_c = blocked.shape[0] - size_r + 1, blocked.shape[1] - size_c + 1
        free = _windows_free(blocked, room_r, room_c)
        out = np.zeros((n_r, n_c), dtype=bool)
        # The plated window starts k cells before the subgrid along the finger axis, k = 0 .. its extra cells.
        for k in range(max(room_r - size_r, room_c - size_c) + 1):
            rows = np.arange(n_r) - (k if across_rows else 0)
            cols = np.arange(n_c) - (0 if across_rows else k)
            ok_r, ok_c = (rows >= 0) & (rows < free.shape[0]), (cols >= 0) & (cols < free.shape[1])
            out[np.ix_(ok_r, ok_c)] |= free[np.ix_(rows[ok_r], cols[ok_c])]
        return out

    return admissible


def _windows_free(blocked: NDArray[np.bool_], rows: int, cols: int) -> NDArray[np.bool_]:
    """Whether every rows x cols window (by its top-left cell) is free of blocked cells."""
    if rows > blocked.shape[0] or cols > blocked.shape[1]:
        return np.zeros((0, 0), dtype=bool)
    windows = np.lib.stride_tricks.sliding_window_view(blocked, (rows, cols))
    return ~windows.any(axis=(2, 3))


def close_finger_gap(runner: CellRunner, push: NDArray[np.float64], *, half_width_m: float, grasp_depth_m: float,
                     result: PrimitiveResult) -> None:
    """Close the gap after the release (the module docstring): ``push`` a unit vector in R's xy-plane along
    the finger axis, towards the neighbour; ``half_width_m`` the carton's half width along it [m];
    ``grasp_depth_m`` how far below its top the fingertips let go [m]. The events into ``result``."""
    cfg = runner.config
    planning, gripper = cfg.planning, runner.world.gripper
    push = np.asarray(push, dtype=float)
    released = runner.tcp_position.copy()
    over = released + [0.0, 0.0, grasp_depth_m + CLEAR_TOP_M]
    result.events.append(move_to(runner, over, max_speed_m_per_s=planning.contact_speed_m_per_s))
    gripper.move(0.0, cfg.gripper.speed_m_per_s)
    runner.wait_until(lambda: gripper.settled, cfg.gripper.timeout_s)
    back = half_width_m + PADDLE_CLEARANCE_M + PADDLE_M / 2
    result.events.append(move_to(runner, over - back * push, max_speed_m_per_s=planning.approach_speed_m_per_s))
    result.events.append(move_to(runner, released - back * push, max_speed_m_per_s=planning.contact_speed_m_per_s))
    relax(runner)
    event = runner.execute(contact_motion_from_config(
        push, planning, threshold_n=planning.seat_threshold_n, adapt_stiffness=False, name="close_gap",
        max_travel_m=PADDLE_CLEARANCE_M + FINGER_PLATE_M + PUSH_SLACK_M, speed_m_per_s=planning.seat_speed_m_per_s,
        keep_height=True))
    result.events.append(event)
    if event.outcome is MotionOutcome.CONTACT:
        result.notes.append((runner.now, "closed the finger plate's gap"))
    relax(runner)
    # Off the carton's face before the rise: pressed between the paddle and its neighbour, the carton rises
    # with the paddle by friction on both faces, and falls back 18 mm off.
    result.events.append(move_to(runner, runner.tcp_position - BACK_OFF_M * push,
                                 max_speed_m_per_s=planning.contact_speed_m_per_s))


__all__ = ["BACK_OFF_M", "CLEAR_TOP_M", "PADDLE_CLEARANCE_M", "PADDLE_M", "PUSH_SLACK_M", "close_finger_gap",
           "gap_push_in_box", "plate_room"]
