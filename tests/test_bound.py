"""The packing bound (``cobot_fill/strategy/bound.py``, issue 32): a figure of its own, checked on boxes whose
answer is known, its packings checked to be packings (and the checks shown to fail on one that is not)."""

from __future__ import annotations

import ast
import dataclasses
import math
from pathlib import Path

import pytest

from cobot_fill.config.loader import load_scenario
from cobot_fill.strategy import bound as bound_module
from cobot_fill.strategy.bound import (
    FINGER_HALF_WIDTH_M,
    BoundItem,
    Placed,
    Rect,
    area_bound,
    gripper_clearance_m,
    layer_count,
    packing_bound,
    scenario_bound,
    solve_rectangles,
)
from cobot_fill.strategy.bound_lattice import best_rows, disc_bounds, grasp_pitch

ROOT = Path(__file__).resolve().parents[1]
CYLINDER_6 = BoundItem.cylinder(0.06, 0.06)
CARTON = BoundItem.carton(0.090, 0.050, 0.050)
TOL = 1e-9


def packing_faults(placements: tuple[Placed, ...], box_xy: tuple[float, float]) -> list[str]:
    """What makes ``placements`` no packing of the box (empty: none): an item past a wall, two discs closer
    than a diameter, two rectangles (a disc's bounding square among them) overlapping."""
    faults = []
    for p in placements:
        for axis in (0, 1):
            low, high = p.center_m[axis] - p.extent_m[axis] / 2, p.center_m[axis] + p.extent_m[axis] / 2
            if low < -TOL or high > box_xy[axis] + TOL:
                faults.append(f"item {p.item} past a wall along axis {axis}")
    for k, a in enumerate(placements):
        for b in placements[k + 1:]:
            if a.item == b.item:
                faults.append(f"item {a.item} placed twice")
            if a.circle and b.circle and a.extent_m == b.extent_m and a.extent_m[0] == a.extent_m[1]:
                if math.dist(a.center_m, b.center_m) < a.extent_m[0] - TOL:
                    faults.append(f"discs {a.item} and {b.item} overlap")
            elif all(abs(a.center_m[i] - b.center_m[i]) < (a.extent_m[i] + b.extent_m[i]) / 2 - TOL for i in (0, 1)):
                faults.append(f"rectangles {a.item} and {b.item} overlap")
    return faults


def plate_faults(placements: tuple[Placed, ...], clearance_m: float, shortest_m: float) -> list[str]:
    """Pairs of cartons grasped along the same axis, side by side across it with both plates facing the
    other's side, closer than ``clearance_m`` (the hand's model, bound.py's docstring)."""
    faults = []
    reach = shortest_m / 2 + FINGER_HALF_WIDTH_M
    for k, a in enumerate(placements):
        for b in placements[k + 1:]:
            if a.circle or b.circle or a.rotated != b.rotated:
                continue
            along, across = (1, 0) if a.rotated else (0, 1)
            if abs(a.center_m[along] - b.center_m[along]) >= reach - TOL:
                continue
            gap = abs(a.center_m[across] - b.center_m[across]) - (a.extent_m[across] + b.extent_m[across]) / 2
            if gap < clearance_m - TOL:
                faults.append(f"cartons {a.item} and {b.item}: {gap * 1000:.1f} mm apart across their grasp")
    return faults


def test_the_checks_reject_what_is_no_packing():
    disc = Placed(0, (0.03, 0.03), (0.06, 0.06), False, True)
    assert packing_faults((disc, Placed(1, (0.09, 0.03), (0.06, 0.06), False, True)), (0.2, 0.1)) == []
    assert packing_faults((disc, Placed(1, (0.08, 0.03), (0.06, 0.06), False, True)), (0.2, 0.1)) != []
    carton = Placed(0, (0.045, 0.025), (0.09, 0.05), False, False)
    assert packing_faults((carton, Placed(1, (0.045, 0.07), (0.09, 0.05), False, False)), (0.2, 0.1)) != []
    assert packing_faults((Placed(1, (0.19, 0.07), (0.05, 0.09), True, False),), (0.2, 0.1)) != []  # past walls
    touching = Placed(1, (0.045, 0.075), (0.09, 0.05), False, False)
    assert packing_faults((carton, touching), (0.2, 0.1)) == []
    assert plate_faults((carton, touching), 0.005, 0.09) != []
    assert plate_faults((carton, Placed(1, (0.045, 0.08), (0.09, 0.05), False, False)), 0.005, 0.09) == []


def test_the_default_box_holds_20_cylinders_by_the_square_lattice():
    result = packing_bound((0.305, 0.245), [CYLINDER_6] * 20)
    assert (result.items, result.optimal, result.upper_bound) == (20, True, 20)  # the whole stream
    assert "square lattice" in result.method and "Oler's bound 22" in result.method
    assert (result.density_bound, result.oler_bound, result.solver_upper_bound) == (23, 22, None)
    assert packing_faults(result.placements, (0.305, 0.245)) == []
    more = packing_bound((0.305, 0.245), [CYLINDER_6] * 30)
    assert (more.items, more.optimal, more.upper_bound) == (20, False, 22)  # a packing found, below Oler
    # Hexagonal rows: 5 and 4 discs along 0.305 m (it fits 5.08, not 5.5), 4 rows across 0.245 m: 18; along
    # 0.245 m, 4 and 3 discs in 5 rows: 18 too. Both fewer than the square lattice's 20.
    rows_across = 1 + math.floor((0.245 - 0.06) / (0.06 * math.sqrt(3) / 2))
    assert rows_across == 4 and 5 + 4 + 5 + 4 == 18 < best_rows(0.305, 0.245, 0.06).count == 20
    assert best_rows(0.305, 0.245, 0.06).in_grooves == 0


def test_hexagonal_rows_hold_more_where_the_width_fits_4_6_discs():
    box = (0.30, 4.6 * 0.06)  # 5 discs a row, 4 square rows (20) or 5 rows in grooves: 5 + 4 + 5 + 4 + 5
    result = packing_bound(box, [CYLINDER_6] * 30)
    assert result.items == 23 and "grooves" in result.method
    assert packing_faults(result.placements, box) == []
    assert result.items <= result.oler_bound == disc_bounds(*box, 0.06).oler <= result.density_bound


def test_oler_bound_is_exact_on_a_row_and_zero_when_no_disc_fits():
    assert disc_bounds(0.30, 0.06, 0.06).oler == 5 == best_rows(0.30, 0.06, 0.06).count
    assert disc_bounds(0.05, 0.30, 0.06) == disc_bounds(0.05, 0.30, 0.06).__class__(0, 0)


def test_nine_cartons_fit_three_by_three_with_10_mm_slack_and_the_solver_proves_it():
    box = (3 * 0.090 + 0.010, 3 * 0.050 + 0.010)
    result = packing_bound(box, [CARTON] * 12, time_limit_s=1.5)
    assert (result.items, result.optimal, result.solver_upper_bound, result.area_bound) == (9, True, 9, 9)
    assert packing_faults(result.placements, box) == []
    assert result.time_limit_s == 1.5 and result.solve_time_s >= 0.0  # the limit went to the solver
    assert "CP-SAT" in result.method


def test_turned_cartons_fit_where_no_single_orientation_does():
    """A pinwheel: four 90 x 50 mm cartons about a 40 mm hole in a 141 mm square; either orientation alone
    holds two."""
    box = (0.141, 0.141)
    result = packing_bound(box, [CARTON] * 6, time_limit_s=1.0)
    assert result.items == 4 and result.optimal
    assert packing_faults(result.placements, box) == []
    assert {p.rotated for p in result.placements} == {False, True}
    one_way = solve_rectangles((282, 282), tuple(Rect(180, 100, False, 0, 0, ("c",)) for _ in range(6)),
                               time_limit_s=1.0)
    assert len(one_way.placed) == 2 and one_way.optimal and one_way.time_limit_s == 1.0


def test_a_mixed_stream_stays_within_its_area_bound():
    stream = ([BoundItem.cylinder(0.05, 0.06)] * 5 + [BoundItem.carton(0.100, 0.055, 0.055)] * 5
              + [BoundItem.cylinder(0.07, 0.06)] * 4)
    box = (0.305, 0.245)
    result = packing_bound(box, stream, time_limit_s=0.5)
    assert result.items <= result.upper_bound <= result.area_bound == area_bound(
        0.305 * 0.245, [item.area_m2 for item in stream])
    assert result.items >= 9 and "bounding square" in result.method
    assert packing_faults(result.placements, box) == []
    assert all(p.circle == (stream[p.item].shape == "cylinder") for p in result.placements)


def test_the_area_bound_takes_the_smallest_first():
    assert area_bound(10.0, [4.0, 1.0, 3.0, 5.0]) == 3  # 1 + 3 + 4 = 8; with 5 it passes 10
    assert area_bound(10.0, [2.5] * 4) == 4 and area_bound(9.99, [2.5] * 4) == 3


def test_layers_stack_the_floor_figure_capped_at_the_stream():
    assert layer_count(0.12, 0.008, (0.06,), 2) == 2
    assert layer_count(0.12, 0.008, (0.06,), 5) == 2  # 128 mm over 60 mm items
    assert layer_count(0.10, 0.008, (0.05, 0.06), 3) == 2  # the lowest items decide
    assert layer_count(0.05, 0.008, (0.06,), 3) == 1
    result = packing_bound((0.305, 0.245), [CYLINDER_6] * 44, layers=2)
    assert (result.items, result.per_layer, result.layers, result.upper_bound) == (40, (20, 20), 2, 44)
    few = packing_bound((0.305, 0.245), [CYLINDER_6] * 26, layers=2)
    assert (few.items, few.per_layer, few.optimal) == (26, (20, 6), True)
    cartons = packing_bound((0.28, 0.16), [CARTON] * 20, layers=3, time_limit_s=1.0)
    assert (cartons.items, cartons.per_layer) == (20, (9, 9, 2)) and cartons.optimal


def test_the_hands_figure_is_at_most_the_geometric_one():
    box = (0.28, 0.155)  # three rows of 50 mm with 5 mm between them need 160 mm
    geometric = packing_bound(box, [CARTON] * 12, time_limit_s=1.0)
    hand = packing_bound(box, [CARTON] * 12, clearance_m=gripper_clearance_m(), time_limit_s=1.0)
    assert hand.items < geometric.items == 9 and hand.optimal
    assert packing_faults(hand.placements, box) == []
    assert plate_faults(hand.placements, gripper_clearance_m(), 0.090) == []
    assert plate_faults(geometric.placements, gripper_clearance_m(), 0.090) != []  # touching rows
    exact = packing_bound((0.28, 0.16), [CARTON] * 12, clearance_m=gripper_clearance_m(), time_limit_s=1.0)
    assert exact.items == 9 and plate_faults(exact.placements, gripper_clearance_m(), 0.090) == []
    discs = (0.30, 0.276)
    assert packing_bound(discs, [CYLINDER_6] * 30, clearance_m=gripper_clearance_m()).items \
        < packing_bound(discs, [CYLINDER_6] * 30).items == 23


def test_the_hand_needs_no_room_stacked_straight_and_some_in_the_grooves():
    d = 0.06
    assert grasp_pitch(d, 0.005, FINGER_HALF_WIDTH_M, grooved=False) == d
    pitch = grasp_pitch(d, 0.005, FINGER_HALF_WIDTH_M, grooved=True)
    assert d * math.sqrt(3) / 2 < pitch < d
    assert grasp_pitch(d, 0.0, FINGER_HALF_WIDTH_M, grooved=True) == pytest.approx(d * math.sqrt(3) / 2)


def test_results_are_cached_on_the_inputs():
    items = [BoundItem.carton(0.1, 0.055, 0.055)] * 4 + [CARTON] * 4
    first = packing_bound((0.20, 0.12), items, time_limit_s=0.5)
    hits = bound_module._floor.cache_info().hits
    again = packing_bound((0.20, 0.12), list(reversed(items)), time_limit_s=0.5)  # the same stream, reordered
    assert bound_module._floor.cache_info().hits == hits + 1 and again.items == first.items
    reordered = list(reversed(items))  # the placements index the stream as given
    assert all(reordered[p.item].length_m == pytest.approx(p.extent_m[1 if p.rotated else 0])
               for p in again.placements)


@pytest.mark.parametrize("scene", ["default", "cartons"])
def test_a_scenario_gives_its_geometric_and_hands_figures(scene):
    config = load_scenario(ROOT / "scenes" / f"{scene}.toml")
    geometric = scenario_bound(config, gripper=False, time_limit_s=0.5)
    hand = scenario_bound(config, gripper=True, time_limit_s=0.5)
    assert hand.upper_bound <= geometric.upper_bound and hand.clearance_m == gripper_clearance_m() > 0
    assert geometric.stream == config.scene.items.count and geometric.layers == 1
    box = (config.scene.box.inner_length_m, config.scene.box.inner_width_m)
    assert packing_faults(geometric.placements, box) == [] and packing_faults(hand.placements, box) == []


def test_the_bound_shares_nothing_with_the_planner():
    for name in ("bound.py", "bound_lattice.py", "bound_rectangles.py"):
        tree = ast.parse((ROOT / "cobot_fill" / "strategy" / name).read_text())
        imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
        imported |= {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names}
        for forbidden in ("mujoco", "cobot_fill.task", "cobot_fill.strategy.placement",
                          "cobot_fill.strategy.grid_geometry", "cobot_fill.strategy.reference_packer",
                          "cobot_fill.strategy.layers", "cobot_fill.strategy.footprint"):
            assert not any(m == forbidden or m.startswith(forbidden + ".") for m in imported if m), (name, forbidden)


def test_a_run_that_beats_the_bound_is_not_accepted():
    """The acceptance's 'within the bound' can fail: a robot that put more of the stream in the box than the
    bound's packing holds would mean the bound is no bound (RunOutcome.within_bound)."""
    from cobot_fill.experiments.scenario_runs import RunOutcome
    from cobot_fill.task.report import RunReport

    assert RunOutcome(RunReport.model_construct(fill_vs_bound=1.0)).within_bound
    assert RunOutcome(RunReport.model_construct(fill_vs_bound=None)).within_bound  # an empty stream
    beaten = RunOutcome(RunReport.model_construct(fill_vs_bound=21 / 20))
    assert not beaten.within_bound


def test_the_geometric_figure_is_never_below_the_hands(monkeypatch):
    """A solver stopped by its limit may find more with the plates' gaps than without; every packing with
    the gaps is one without them, so the geometric figure takes it (scenario_bounds)."""
    import cobot_fill.strategy.bound as bound

    config = load_scenario(ROOT / "scenes" / "cartons.toml")
    real = bound.scenario_bound

    def weak_geometric(config, *, gripper, time_limit_s=bound.SCENARIO_TIME_LIMIT_S):
        found = real(config, gripper=gripper, time_limit_s=time_limit_s)
        return found if gripper else dataclasses.replace(found, items=found.items - 3, placements=found.placements[:-3])

    monkeypatch.setattr(bound, "scenario_bound", weak_geometric)
    geometric, hand = bound.scenario_bounds(config)
    assert geometric.items == hand.items and "the hand's packing" in geometric.method


def test_bench_bound_exits_1_when_a_pair_takes_longer_than_its_budget(monkeypatch, capsys):
    """tools/bench_bound.py's verdict sets its exit code: within a generous budget 0, over a negative one 1."""
    from conftest import load_tool

    tool = load_tool("bench_bound")
    monkeypatch.setattr(tool, "SCENES", ("default",))
    assert tool.main(["--budget-s", "10"]) == 0 and "PASS" in capsys.readouterr().out
    assert tool.main(["--budget-s", "-1"]) == 1 and "FAIL" in capsys.readouterr().out


@pytest.mark.parametrize("gripper", [False, True])
def test_a_long_stream_the_solver_finds_no_packing_for_in_its_time_gets_the_shelves(gripper):
    """32 items of scenes/mixed.toml (seed 2) in the default box: CP-SAT found no packing in its 0.9 s and the
    bound read 0 items; it is a packing of 12 or more now (the retry with more work). The shelf packing, the
    figure where the solver finds less, is a packing too, with the hand's plates."""
    from cobot_fill.strategy.bound import UNIT_M, _rects, shelf_packing

    config = load_scenario(ROOT / "scenes" / "mixed.toml", ["scene.items.count=32", "seed=2"])
    found = scenario_bound(config, gripper=gripper)
    assert found.items >= 12 and packing_faults(found.placements, (0.305, 0.245)) == []
    items = tuple(BoundItem.carton(0.100, 0.055, 0.055) for _ in range(12))
    clearance = gripper_clearance_m()
    rects = _rects(items, clearance, FINGER_HALF_WIDTH_M)
    box = (int(0.305 / UNIT_M), int(0.245 / UNIT_M))
    shelves = shelf_packing(box, rects)
    placed = tuple(Placed(k, ((x + sx / 2) * UNIT_M, (y + sy / 2) * UNIT_M), (sx * UNIT_M, sy * UNIT_M), turned,
                          False) for k, x, y, sx, sy, turned in shelves)
    assert len(placed) >= 6 and packing_faults(placed, (0.305, 0.245)) == []
    assert plate_faults(placed, clearance, 0.100) == []
