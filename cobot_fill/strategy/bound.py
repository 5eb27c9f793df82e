"""A packing bound that shares nothing with our planner: the most of a stream's items that fit the box, any
subset of them, found by methods of their own (no grid, no Alg. 1, no reference packer; issue 32).

**Methods, by stream** (the result's ``method`` says which):

- *cartons* (rectangles): OR-tools CP-SAT. Each item has an optional rectangle in each orientation (its
  length along B's x, or turned), ``add_no_overlap_2d``, and the most present items is the objective, within
  a limit of work, on one worker and a fixed seed (deterministic:
  :data:`~cobot_fill.strategy.bound_rectangles.DETERMINISTIC_PER_S`).
  Coordinates are integers of :data:`UNIT_M` (0.5 mm): the items' sizes rounded up and the box's down,
  so that the solver's packing is a real one (its bound is then the
  bound of that rounded problem: the two differ only where a packing fits with less than 0.5 mm to spare).
  Identical items are interchangeable: present ones come first, ordered by their corner (x, then y).
  ``optimal`` is CP-SAT's OPTIMAL; ``solver_upper_bound`` is its ``best_objective_bound``.
- *equal cylinders*: the best row pattern of equal discs (:mod:`~cobot_fill.strategy.bound_lattice`: square,
  hexagonal and mixed rows, both ways round), a packing found, against the plane's density bound (beside it)
  and Oler's rigorous one (the upper bound); ``optimal`` only when the count meets Oler's bound (or the
  stream's length).
- *mixed streams*: CP-SAT on the items' rectangles, a cylinder's being its bounding square: a real packing
  (a disc fits its square), not a bound; the area bound is the upper one.

``area_bound``: the most of the stream's items, smallest first, whose areas (a disc's real area) add up to
the box's area or less (for one kind: floor(box area / item area)). ``upper_bound``: the tightest of the
figures above that is a proven upper bound (the stream's length included).

**Layers** (``layers`` > 1): as many layers as :func:`layer_count` allows under the fill height; the floor's
figure per layer (no layer holds more than the floor), the whole capped at the stream's length. With mixed
kinds the layers' items are counted as if each layer could have the floor's pick (a bound, not a packing).

**The hand's figure** (``clearance_m`` > 0; :func:`gripper_clearance_m`, the finger plate's thickness). The
Franka Hand grasps a carton across its width, a plate ``clearance_m`` thick and 2·``plate_half_width_m``
wide (``models/panda/panda.xml``: ``left_finger_col`` / ``right_finger_col``, 5 mm x 20 mm x 55 mm) standing
out of the middle of each long side. A carton put down beside one already in the box has its plate between
the two wherever the plate faces the other's side: the gap is one plate (the first one's plates have
left). The model asks no more than that of any order of placing, so that it stays a relaxation of what the
hand can do. Two cartons grasped along the same axis of B, side by side across it, need the plate's gap
when *both* plates face the other's side (whichever came second then had its plate there): their middles
less than min(L_a, L_b)/2 + ``plate_half_width_m`` apart along their lengths. Each carton has a *plate
strip* at its middle: L_min/2 + ``plate_half_width_m`` along its length (L_min: the stream's shortest
carton) and ``clearance_m``/2 out of each long side; the strips of cartons grasped along the same axis do
not overlap (a second ``add_no_overlap_2d`` per axis). Turned against each other or beside a cylinder,
nothing extra (one may have come first); a plate over a lower neighbour is not modelled (it passes over).
The strips may stand over the walls (the plates pass over the wall tops on one layer; ``plates_over_walls``
False keeps them inside, the layered box's fingers going below the wall tops). The strategy pads a
carton's footprint more (5 mm each side, :mod:`cobot_fill.task.held_item`): a plan's margin, not the
hand's need. A cylinder is grasped across a diameter at an angle the hand chooses: stacked
straight the plates go along the diagonals, into 0.41·d of room; in the grooves of a hexagonal row they do
not fit, and its rows are pitched apart (:func:`~cobot_fill.strategy.bound_lattice.grasp_pitch`). The
geometric bounds (area, density, Oler) hold for the hand's figure too.

No simulator, no task, nothing of Alg. 1: :class:`~cobot_fill.strategy.box.BoxGeometry` and OR-tools only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import lru_cache
from time import perf_counter
from typing import Any, Literal

from cobot_fill.strategy.bound_lattice import best_rows, disc_bounds
from cobot_fill.strategy.bound_rectangles import Rect, SolverResult, shelf_packing, solve_rectangles
from cobot_fill.strategy.box import BoxGeometry, as_box

#: The solver's unit of length [m].
UNIT_M = 0.0005
#: A finger plate's thickness: the gap it needs beside a carton across its grasp [m]
#: (``models/panda/panda.xml``, ``left_finger_col`` half-sizes 0.010 0.0025 0.0275).
FINGER_PLATE_M = 0.005
#: Half a finger plate's width, along the carton's length at its middle [m] (the same geom).
FINGER_HALF_WIDTH_M = 0.010
#: The time limit of one call [s], and of each of the pair :func:`scenario_bound` solves for a report.
DEFAULT_TIME_LIMIT_S = 2.0
SCENARIO_TIME_LIMIT_S = 0.9
_EPS = 1e-9


# ----- CP-SAT on rectangles (integer units of UNIT_M): strategy/bound_rectangles.py -----


def gripper_clearance_m() -> float:
    """The clearance the hand's figure takes [m]: one finger plate (the module docstring)."""
    return FINGER_PLATE_M


@dataclass(frozen=True)
class BoundItem:
    """One item of the stream: a carton ``length_m`` x ``width_m`` (its width the one grasped across) or a
    cylinder (length = width = its diameter), ``height_m`` high [m]."""

    shape: Literal["cylinder", "carton"]
    length_m: float
    width_m: float
    height_m: float

    def __post_init__(self) -> None:
        if self.shape not in ("cylinder", "carton"):
            raise ValueError(f"shape must be 'cylinder' or 'carton', got {self.shape!r}")
        for name in ("length_m", "width_m", "height_m"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f"{name} must be a positive finite number, got {value}")
        if self.shape == "cylinder" and self.length_m != self.width_m:
            raise ValueError("a cylinder's length_m and width_m are both its diameter")

    @classmethod
    def cylinder(cls, diameter_m: float, height_m: float) -> BoundItem:
        return cls("cylinder", diameter_m, diameter_m, height_m)

    @classmethod
    def carton(cls, length_m: float, width_m: float, height_m: float) -> BoundItem:
        return cls("carton", length_m, width_m, height_m)

    @property
    def area_m2(self) -> float:
        """The floor it covers [m^2] (a disc's real area)."""
        return math.pi * self.length_m ** 2 / 4 if self.shape == "cylinder" else self.length_m * self.width_m


@dataclass(frozen=True)
class Placed:
    """One item of a packing found: its index in the stream, its centre [m] in B, its extent along B's x
    and y [m] (the solver's rounded-up rectangle; a disc's diameter), whether it is turned (its length
    along B's y), and whether it is a disc."""

    item: int
    center_m: tuple[float, float]
    extent_m: tuple[float, float]
    rotated: bool
    circle: bool


@dataclass(frozen=True)
class PackingBound:
    """The most of a stream's items that fit the box (the module docstring): ``items`` found (a packing on
    one layer: ``placements``), how (``method``), whether proven the most (``optimal``), CP-SAT's own bound
    (None without the solver), the area bound, the proven ``upper_bound``, the discs' density and Oler
    bounds (None but for equal cylinders), the solve time and the limit given to the solver [s], the items
    per layer and the layers, the clearance of the hand's figure [m] (0: the items' own outlines) and the
    stream's length."""

    items: int
    method: str
    optimal: bool
    solver_upper_bound: int | None
    area_bound: int
    solve_time_s: float
    per_layer: tuple[int, ...]
    layers: int
    placements: tuple[Placed, ...] = field(repr=False)
    upper_bound: int = 0
    density_bound: int | None = None
    oler_bound: int | None = None
    time_limit_s: float | None = None
    clearance_m: float = 0.0
    stream: int = 0


def area_bound(box_area_m2: float, areas_m2: list[float] | tuple[float, ...]) -> int:
    """The most items, smallest first, whose areas [m^2] add up to ``box_area_m2`` or less."""
    total, count = 0.0, 0
    for area in sorted(areas_m2):
        total += area
        if total > box_area_m2 * (1 + _EPS):
            break
        count += 1
    return count


def layer_count(fill_height_m: float, tolerance_m: float, heights_m: tuple[float, ...], max_layers: int) -> int:
    """The most layers any of the items stack under the fill height: floor((fill + tolerance) / the lowest
    height), at most ``max_layers``, at least 1 (``ScenarioConfig.stack_height_m``'s rule)."""
    return max(1, min(int(max_layers), int((fill_height_m + tolerance_m) // min(heights_m))))


def _canonical(items: tuple[BoundItem, ...]) -> list[int]:
    """The stream's indices, identical floor outlines together (by shape, length, width, height)."""
    return sorted(range(len(items)), key=lambda k: (items[k].shape, items[k].length_m, items[k].width_m,
                                                    items[k].height_m, k))


def _units(value_m: float, *, up: bool) -> int:
    return math.ceil(value_m / UNIT_M - 1e-6) if up else math.floor(value_m / UNIT_M + 1e-6)


def _rects(items: tuple[BoundItem, ...], clearance_m: float, half_width_m: float) -> tuple[Rect, ...]:
    """The solver's rectangles (units): a cylinder's bounding square; a carton's two orientations, with
    their plate strips when ``clearance_m`` > 0 (the module docstring; rounded down: a relaxation)."""
    plate = _units(clearance_m / 2, up=False)  # half the gap out of each side
    shortest = min((item.length_m for item in items if item.shape == "carton"), default=0.0)
    strip = _units(shortest / 2 + half_width_m, up=False)
    rects = []
    for item in items:
        length, width = _units(item.length_m, up=True), _units(item.width_m, up=True)
        carton = item.shape == "carton"
        strips = carton and plate > 0
        turns = carton and (length != width or strips)
        rects.append(Rect(length, width, turns, plate if strips else 0, min(strip, length) if strips else 0,
                          (item.shape, length, width)))
    return tuple(rects)


def _cpsat_floor(box: tuple[float, float], items: tuple[BoundItem, ...], clearance_m: float,
                 half_width_m: float, plates_over_walls: bool, time_limit_s: float) -> PackingBound:
    n = len(items)
    rects = _rects(items, clearance_m, half_width_m)
    units = (_units(box[0], up=False), _units(box[1], up=False))
    solved: SolverResult = solve_rectangles(units, rects, time_limit_s=time_limit_s,
                                            strips_over_walls=plates_over_walls)
    placements = tuple(Placed(k, ((x + sx / 2) * UNIT_M, (y + sy / 2) * UNIT_M), (sx * UNIT_M, sy * UNIT_M),
                              rotated, items[k].shape == "cylinder") for k, x, y, sx, sy, rotated in solved.placed)
    area = area_bound(box[0] * box[1], [item.area_m2 for item in items])
    discs = any(item.shape == "cylinder" for item in items)
    exact = solved.optimal and not discs  # CP-SAT's optimum is the rectangles', a disc is not its square
    upper = min(n, area) if discs else min(n, area, solved.upper_bound)
    count = len(placements)
    if discs:
        method = ("CP-SAT on the items' rectangles (a cylinder's bounding square): a packing of the squares; "
                  "the area bound (discs by their real area) is the upper one")
    else:
        method = "CP-SAT on the cartons' rectangles, both orientations"
    if clearance_m > 0:
        method += f"; the hand's plates: {clearance_m * 1000:g} mm between cartons side by side across the grasp"
    return PackingBound(count, method, exact or count >= upper, solved.upper_bound, area, solved.wall_time_s,
                        (count,), 1, placements, upper_bound=max(upper, count), time_limit_s=solved.time_limit_s,
                        clearance_m=clearance_m, stream=n)


def _disc_floor(box: tuple[float, float], items: tuple[BoundItem, ...], clearance_m: float,
                half_width_m: float) -> PackingBound:
    start, n, d = perf_counter(), len(items), items[0].length_m
    rows = best_rows(box[0], box[1], d, clearance_m, half_width_m if clearance_m > 0 else 0.0)
    bounds = disc_bounds(box[0], box[1], d)
    count = min(n, rows.count)
    placements = tuple(Placed(k, center, (d, d), False, True) for k, center in enumerate(rows.centers_m[:count]))
    upper = min(n, bounds.oler)  # the density bound is the plane's: labelled, not relied on
    area = area_bound(box[0] * box[1], [item.area_m2 for item in items])
    grasp = (f"; the hand's plates ({clearance_m * 1000:g} mm) between the discs, rows in grooves pitched apart"
             if clearance_m > 0 else "")
    method = (f"best row pattern of equal discs: {rows.label} (a packing found{grasp}); "
              f"Oler's bound {bounds.oler} (rigorous), the plane's density bound {bounds.density}")
    return PackingBound(count, method, count >= upper, None, area, perf_counter() - start, (count,), 1,
                        placements, upper_bound=upper, density_bound=bounds.density, oler_bound=bounds.oler,
                        clearance_m=clearance_m, stream=n)


@lru_cache(maxsize=512)
def _floor(box: tuple[float, float], items: tuple[BoundItem, ...], clearance_m: float, half_width_m: float,
           plates_over_walls: bool, time_limit_s: float) -> PackingBound:
    """The one-layer figure of a canonically ordered stream (cached)."""
    if not items:
        return PackingBound(0, "an empty stream", True, 0, 0, 0.0, (0,), 1, (), stream=0, clearance_m=clearance_m)
    if all(item.shape == "cylinder" and item.length_m == items[0].length_m for item in items):
        return _disc_floor(box, items, clearance_m, half_width_m)
    return _cpsat_floor(box, items, clearance_m, half_width_m, plates_over_walls, time_limit_s)


def _layered(floor: PackingBound, items: tuple[BoundItem, ...], box: BoxGeometry, layers: int) -> PackingBound:
    """The floor's figure on ``layers`` layers, capped at the stream's length (the module docstring)."""
    n, per, left = len(items), [], len(items)
    for _ in range(layers):
        per.append(min(floor.items, left))
        left -= per[-1]
    upper = min(n, layers * floor.upper_bound)
    area = area_bound(layers * box.area_m2, [item.area_m2 for item in items])
    one_kind = len({(item.shape, item.length_m, item.width_m) for item in items}) == 1
    how = ("the floor's packing on each layer" if one_kind
           else "the floor's figure on each layer, as if each could have the floor's pick (a bound, not a packing)")
    solver = None if floor.solver_upper_bound is None else min(n, layers * floor.solver_upper_bound)
    return PackingBound(sum(per), f"{floor.method}; {layers} layers: {how}",  # mixed: not proven a packing
                        one_kind and (floor.optimal or sum(per) >= upper), solver, area, floor.solve_time_s,
                        tuple(per), layers, floor.placements, upper_bound=max(upper, sum(per)),
                        density_bound=floor.density_bound, oler_bound=floor.oler_bound,
                        time_limit_s=floor.time_limit_s, clearance_m=floor.clearance_m, stream=n)


def packing_bound(box_xy_m: BoxGeometry | tuple[float, float], items: list[BoundItem] | tuple[BoundItem, ...], *,
                  layers: int = 1, clearance_m: float = 0.0, plate_half_width_m: float = FINGER_HALF_WIDTH_M,
                  plates_over_walls: bool = True, time_limit_s: float = DEFAULT_TIME_LIMIT_S) -> PackingBound:
    """The most of ``items`` (any subset) that fit the box's inner floor ``box_xy_m`` (length along B's x,
    width [m], or its :class:`BoxGeometry`) on ``layers`` layers (:func:`layer_count`), the items' own
    outlines (``clearance_m`` = 0) or the hand's (``clearance_m`` > 0: :func:`gripper_clearance_m`), the
    solver given ``time_limit_s`` [s]. Cached on the inputs; the placements' ``item`` index ``items``."""
    box, items = as_box(box_xy_m), tuple(items)
    if layers < 1 or time_limit_s <= 0 or clearance_m < 0:
        raise ValueError(f"layers >= 1, time_limit_s > 0 and clearance_m >= 0, got {layers}, {time_limit_s}, "
                         f"{clearance_m}")
    order = _canonical(items)
    floor = _floor(box.size_xy, tuple(items[k] for k in order), float(clearance_m), float(plate_half_width_m),
                   bool(plates_over_walls), float(time_limit_s))
    placements = tuple(Placed(order[p.item], p.center_m, p.extent_m, p.rotated, p.circle) for p in floor.placements)
    floor = replace(floor, placements=placements)
    return floor if layers == 1 else _layered(floor, items, box, layers)


def scenario_items(config: Any) -> tuple[BoundItem, ...]:
    """The conveyor's stream of a scenario (``config.scene.items``, read by attribute: its kinds and the
    seeded stream, as the report's ``ideal_pack``)."""
    kinds = config.scene.items.item_kinds
    return tuple(BoundItem(kind.shape, kind.length_m, kind.width_m, kind.height)
                 for kind in (kinds[k] for k in config.scene.items.stream(config.seed)))


def scenario_bound(config: Any, *, gripper: bool, time_limit_s: float = SCENARIO_TIME_LIMIT_S) -> PackingBound:
    """:func:`packing_bound` of a scenario's box and stream (a ``ScenarioConfig``, read by attribute): its
    layers when ``task.max_layers`` > 1 (:func:`layer_count` under ``fill_height_m`` with the support
    tolerance), the hand's figure when ``gripper`` (its plates inside the walls in a layered box, whose
    fingers go below the wall tops). The geometric and the hand's figure take ``time_limit_s`` each."""
    items = scenario_items(config)
    layers = 1
    if config.layered and items:
        layers = layer_count(config.fill_height_m, config.strategy.support.tolerance_m,
                             tuple(item.height_m for item in items), config.task.max_layers)
    return packing_bound(BoxGeometry.from_config(config.scene.box), items, layers=layers,
                         clearance_m=gripper_clearance_m() if gripper else 0.0,
                         plates_over_walls=not config.layered, time_limit_s=time_limit_s)


def scenario_bounds(config: Any, *, time_limit_s: float = SCENARIO_TIME_LIMIT_S) -> tuple[PackingBound, PackingBound]:
    """(the geometric figure, the hand's) of a scenario (:func:`scenario_bound`). Every packing the hand
    can place is a packing of the items' own outlines: where the solver, stopped by its limit, found more
    with the plates' gaps than without, the geometric figure takes the hand's packing (its method says so)."""
    geometric = scenario_bound(config, gripper=False, time_limit_s=time_limit_s)
    hand = scenario_bound(config, gripper=True, time_limit_s=time_limit_s)
    if hand.items > geometric.items:
        geometric = replace(geometric, items=hand.items, per_layer=hand.per_layer, placements=hand.placements,
                            optimal=hand.items >= geometric.upper_bound,
                            method=f"{geometric.method}; the hand's packing, which holds more than the one "
                                   f"found without its gaps")
    return geometric, hand


__all__ = ["DEFAULT_TIME_LIMIT_S", "FINGER_HALF_WIDTH_M", "FINGER_PLATE_M", "SCENARIO_TIME_LIMIT_S", "UNIT_M",
           "BoundItem", "PackingBound", "Placed", "Rect", "SolverResult", "area_bound", "gripper_clearance_m",
           "layer_count", "packing_bound", "scenario_bound", "scenario_bounds", "scenario_items", "shelf_packing",
           "solve_rectangles"]
