"""The packing bound's rectangles (:mod:`cobot_fill.strategy.bound`): CP-SAT's model of optional rectangles
in both orientations with the hand's plate strips, its solve within a limit of work, and a shelf packing
of its own where the solver finds less (integer units of ``bound.UNIT_M``; imports nothing of the planner).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ortools.sat.python import cp_model

#: CP-SAT's workers and seed. One worker and a limit on CP-SAT's deterministic time (its own measure of work)
#: give the same answer in every run; DETERMINISTIC_PER_S of it per second of a call's limit (a report's pair
#: within 1.2 s here: tools/bench_bound.py); the limit x WALL_CAP_FACTOR caps the wall time on a loaded machine.
SOLVER_WORKERS = 1
SOLVER_SEED = 1
DETERMINISTIC_PER_S = 0.22
WALL_CAP_FACTOR = 5.0
#: How much more work CP-SAT gets, once, when it found no packing at all in its time.
UNKNOWN_RETRY_WORK = 4.0


@dataclass(frozen=True)
class Rect:
    """One item for the solver [units]: its ``length`` x ``width`` (along B's x, y unturned), whether it
    may turn, its plate strip (``plate``: how far out of each long side, 0: none; ``strip``: its extent
    along the length, at the middle) and ``key``: items with equal keys are interchangeable."""

    length: int
    width: int
    turns: bool
    plate: int
    strip: int
    key: tuple


@dataclass(frozen=True)
class SolverResult:
    """CP-SAT's answer: the present items (index, x, y of the corner, extent along x, y [units], turned),
    whether OPTIMAL, its best bound, its wall time and the time limit it was given [s]."""

    placed: tuple[tuple[int, int, int, int, int, bool], ...]
    optimal: bool
    upper_bound: int
    wall_time_s: float
    time_limit_s: float


def _add_strip(model: cp_model.CpModel, box: tuple[int, int], x, y, size: tuple[int, int], rect: Rect,
               turned: bool, present, inside: bool):
    """The plate strip of one orientation: across the grasp (B's y unturned, B's x turned), at the middle."""
    (sx, sy), (length, width) = size, box
    if turned:  # the grasp along B's x
        ix = model.new_optional_fixed_size_interval_var(x - rect.plate, sx + 2 * rect.plate, present, "")
        iy = model.new_optional_fixed_size_interval_var(y + (sy - rect.strip) // 2, rect.strip, present, "")
        if inside:
            model.add(x >= rect.plate).only_enforce_if(present)
            model.add(x + sx + rect.plate <= length).only_enforce_if(present)
        return ix, iy
    ix = model.new_optional_fixed_size_interval_var(x + (sx - rect.strip) // 2, rect.strip, present, "")
    iy = model.new_optional_fixed_size_interval_var(y - rect.plate, sy + 2 * rect.plate, present, "")
    if inside:
        model.add(y >= rect.plate).only_enforce_if(present)
        model.add(y + sy + rect.plate <= width).only_enforce_if(present)
    return ix, iy


def _build(box: tuple[int, int], rects: tuple[Rect, ...], strips_over_walls: bool):
    """The model: per item a presence, a corner and an optional rectangle per orientation that fits."""
    model, (length, width) = cp_model.CpModel(), box
    present, corners, choices = [], [], []
    bodies: list[tuple] = []
    strips: dict[bool, list[tuple]] = {False: [], True: []}
    for rect in rects:
        here = model.new_bool_var("")
        x, y = model.new_int_var(0, length, ""), model.new_int_var(0, width, "")
        options = [(rect.length, rect.width, False)] + ([(rect.width, rect.length, True)] if rect.turns else [])
        mine = []
        for sx, sy, turned in options:
            if sx > length or sy > width:
                continue
            b = model.new_bool_var("")
            model.add(x + sx <= length).only_enforce_if(b)
            model.add(y + sy <= width).only_enforce_if(b)
            bodies.append((model.new_optional_fixed_size_interval_var(x, sx, b, ""),
                           model.new_optional_fixed_size_interval_var(y, sy, b, "")))
            if rect.plate > 0:
                strips[turned].append(_add_strip(model, box, x, y, (sx, sy), rect, turned, b, not strips_over_walls))
            mine.append((b, sx, sy, turned))
        model.add(sum(b for b, *_ in mine) == here)
        model.add(x == 0).only_enforce_if(~here)
        model.add(y == 0).only_enforce_if(~here)
        present.append(here)
        corners.append((x, y))
        choices.append(mine)
    for group in (bodies, strips[False], strips[True]):
        if len(group) > 1:
            model.add_no_overlap_2d([g[0] for g in group], [g[1] for g in group])
    for i in range(len(rects) - 1):  # interchangeable items: the present first, their corners in order
        if rects[i].key == rects[i + 1].key:
            model.add_implication(present[i + 1], present[i])
            (xi, yi), (xj, yj) = corners[i], corners[i + 1]
            model.add(xi * (width + 1) + yi < xj * (width + 1) + yj).only_enforce_if(present[i + 1])
    model.add(sum(p * (r.length * r.width) for p, r in zip(present, rects, strict=True)) <= length * width)
    model.maximize(sum(present))
    return model, present, corners, choices


def shelf_packing(box: tuple[int, int], rects: tuple[Rect, ...]) -> tuple[tuple[int, int, int, int, int, bool], ...]:
    """A packing of some of ``rects`` in ``box`` [units] by shelves (the answer when the solver finds none
    better in its time): the tallest first, each laid with its shorter extent along y (counting its plate
    strips out of both long sides, so that no strip meets anything), left to right along a shelf as tall as
    its first; a new shelf above when one is full. Identical items (equal ``key``) take their places in
    index order, the corners ascending, as the model's symmetry breaking wants. The solver's placement
    tuples: (index, x, y, extent along x, along y, turned)."""
    length, width = box

    def laid(rect: Rect) -> tuple[int, int, bool] | None:
        options = [(rect.length, rect.width + 2 * rect.plate, False)]
        if rect.turns:
            options.append((rect.width + 2 * rect.plate, rect.length, True))
        fitting = [o for o in options if o[0] <= length and o[1] <= width]
        return min(fitting, key=lambda o: (o[1], o[0])) if fitting else None

    lay = {k: laid(rect) for k, rect in enumerate(rects)}
    order = sorted((k for k, way in lay.items() if way is not None), key=lambda k: (-lay[k][1], k))
    spots: list[tuple[Rect, int, int, int, int, bool]] = []
    shelf_y, shelf_h, cursor = 0, 0, 0
    for k in order:
        sx, sy, turned = lay[k]
        if cursor + sx > length or sy > shelf_h:  # a new shelf
            if shelf_h and shelf_y + shelf_h + sy > width:
                continue
            shelf_y, shelf_h, cursor = shelf_y + shelf_h, sy, 0
            if cursor + sx > length or shelf_y + sy > width:
                continue
        body = (sx, sy - 2 * rects[k].plate) if not turned else (sx - 2 * rects[k].plate, sy)
        x, y = cursor + (rects[k].plate if turned else 0), shelf_y + (0 if turned else rects[k].plate)
        spots.append((rects[k], x, y, *body, turned))
        cursor += sx
    placed = []
    for key in dict.fromkeys(r.key for r in rects):
        members = [k for k, r in enumerate(rects) if r.key == key]
        mine = sorted((spot for spot in spots if spot[0].key == key), key=lambda p: p[1] * (width + 1) + p[2])
        placed += [(k, x, y, sx, sy, turned) for k, (_, x, y, sx, sy, turned) in zip(members, mine, strict=False)]
    return tuple(sorted(placed))


def solve_rectangles(box: tuple[int, int], rects: tuple[Rect, ...], *, time_limit_s: float,
                     strips_over_walls: bool = True) -> SolverResult:
    """The most of ``rects`` that fit ``box`` [units], by CP-SAT within ``time_limit_s`` [s]; when it finds
    no packing in that time, once more with :data:`UNKNOWN_RETRY_WORK` times the work (32 items of
    scenes/mixed.toml took it 2 s of its 0.9 s to find any); the :func:`shelf_packing` when that is more.
    The shelves are not given to CP-SAT as a hint: from them it found packings of fewer items than without
    in the same work (a box of 13 cartons: 12)."""
    model, present, corners, choices = _build(box, rects, strips_over_walls)
    shelves = shelf_packing(box, rects)
    solver = cp_model.CpSolver()
    solver.parameters.num_workers = SOLVER_WORKERS
    solver.parameters.random_seed = SOLVER_SEED
    for work in (1.0, UNKNOWN_RETRY_WORK):  # found nothing in its time: once more, with more
        solver.parameters.max_deterministic_time = DETERMINISTIC_PER_S * float(time_limit_s) * work
        solver.parameters.max_time_in_seconds = WALL_CAP_FACTOR * float(time_limit_s) * work
        status = solver.solve(model)
        if status != cp_model.UNKNOWN:
            break
    placed = []
    if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        for k, (here, (x, y), mine) in enumerate(zip(present, corners, choices, strict=True)):
            if solver.boolean_value(here):
                _, sx, sy, turned = next(c for c in mine if solver.boolean_value(c[0]))
                placed.append((k, solver.value(x), solver.value(y), sx, sy, turned))
    bound = math.floor(solver.best_objective_bound + 1e-6) if status != cp_model.UNKNOWN else len(rects)
    if len(shelves) > len(placed):
        placed = list(shelves)
    return SolverResult(tuple(placed), status == cp_model.OPTIMAL, bound, solver.wall_time, float(time_limit_s))


__all__ = ["DETERMINISTIC_PER_S", "Rect", "SOLVER_SEED", "SOLVER_WORKERS", "SolverResult", "UNKNOWN_RETRY_WORK",
           "WALL_CAP_FACTOR", "shelf_packing", "solve_rectangles"]
