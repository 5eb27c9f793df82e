"""Filling in layers, without the simulator: the support rule, Alg. 1 on each surface, the layered
reference packer and the fused height map (docs/strategy.md, "Layers"; docs/perception.md, "Height map")."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_tool, random_occupancy
from hypothesis import given, settings
from hypothesis import strategies as st

from cobot_fill.perception.heightmap import FusedHeightmap
from cobot_fill.strategy import BoxGeometry, Footprint, plan_placement, plan_placement_reference
from cobot_fill.strategy.grid_geometry import plates_inside_walls
from cobot_fill.strategy.layers import Layering, layer_grid, plan_on_layers, surfaces
from cobot_fill.strategy.reference_packer import reference_pack
from cobot_fill.strategy.support import SupportRule, centre_over_support, support_share, supported_subgrids

RES = 0.01
CARTON = (0.10, 0.06)  # 10 x 6 cells


def one_carton_top(shape=(24, 30), rows=slice(0, 6), cols=slice(0, 10), height=0.05):
    heights = np.zeros(shape)
    heights[rows, cols] = height
    return heights


def test_the_support_rule_refuses_an_overhanging_goal():
    heights = one_carton_top()
    rule = SupportRule()
    ok = supported_subgrids(heights, 0.05, CARTON, RES, rule, circle=False)
    assert ok[0, 0]  # right on top of the carton below
    assert not ok[0, 3]  # 3 of its 10 columns over the floor: 70 % supported, under the 75 % share
    assert ok[0, 2]  # 80 %
    # A low share allowed, the centre of mass still has to lie over the support polygon.
    lenient = SupportRule(min_share=0.3)
    assert support_share(heights, 0.05, CARTON, RES, circle=False, tolerance_m=0.008)[0, 6] == pytest.approx(0.4)
    assert not centre_over_support(heights, 0.05, (0, 6), CARTON, RES, circle=False, tolerance_m=0.008)
    assert not supported_subgrids(heights, 0.05, CARTON, RES, lenient, circle=False)[0, 6]
    assert supported_subgrids(heights, 0.05, CARTON, RES, lenient, circle=False)[0, 4]  # 60 %, centre at its edge
    # The floor supports everywhere.
    assert supported_subgrids(heights, 0.0, CARTON, RES, rule, circle=False).all()


def test_a_broken_support_rule_would_let_the_overhang_through():
    """The check of the check: with the share test and the centre test both off (share 0+, no hull),
    the overhanging positions come back admissible."""
    heights = one_carton_top()
    share = support_share(heights, 0.05, CARTON, RES, circle=False, tolerance_m=0.008)
    assert (share[0, 3] > 0) and (share[0, 6] > 0)  # what a share-only rule at any threshold would pass
    ok = supported_subgrids(heights, 0.05, CARTON, RES, SupportRule(min_share=1e-6), circle=False)
    assert ok[0, 3]  # centre over the support: only the share stopped it above
    assert not ok[0, 6]  # the centre test stops this one on its own


def test_a_mixed_height_first_layer_gives_the_second_layer_only_its_supported_regions():
    # Floor: cartons 5 cm high over the left half, 6 cm over the right half, a 3-cell gap between.
    heights = np.zeros((24, 30))
    heights[:, :13] = 0.05
    heights[:, 16:] = 0.06
    floor = (heights > 0).astype(float)  # the floor is full
    layering = Layering(fill_height_m=0.12, max_layers=2, layer_step_m=0.05)
    assert surfaces(heights, 0.008) == pytest.approx([0.0, 0.05, 0.06])
    plans = []
    for _ in range(8):
        planned = plan_on_layers(floor, heights, RES, Footprint.rectangle(*CARTON), 0.05, layering)
        assert planned is not None and planned.layer == 1
        (r, c), (rows, cols) = planned.placement.goal_cell, planned.placement.size_rc
        under = heights[r:r + rows, c:c + cols]
        assert np.mean(np.abs(under - planned.surface_m) <= 0.008) >= 0.75  # supported on its own surface
        assert not np.any(under > planned.surface_m + 0.008)  # nothing stands above it
        heights[r:r + rows, c:c + cols] = planned.surface_m + 0.05
        plans.append((planned.surface_m, c))
    # The 5 cm tops take cartons first (the lower surface); one reaching into the gap (columns 13-15)
    # stands at most a fifth over it, none on both surfaces.
    assert [surface for surface, _ in plans] == pytest.approx([0.05] * 4 + [0.06] * 4)
    assert all(c + 10 <= 15 and c + 10 - 13 <= 2 for surface, c in plans if surface < 0.055)
    assert all(c >= 14 for surface, c in plans if surface > 0.055)


def test_layers_stop_at_the_wall_tops_and_at_max_layers():
    full = np.ones((24, 30))
    heights = np.full((24, 30), 0.05)
    item = Footprint.rectangle(*CARTON)
    assert plan_on_layers(full, heights, RES, item, 0.05, Layering(0.10, 2, 0.05)) is not None
    assert plan_on_layers(full, heights, RES, item, 0.05, Layering(0.09, 2, 0.05)) is None  # would pass the fill height
    assert plan_on_layers(full, heights, RES, item, 0.05, Layering(0.20, 1, 0.05)) is None  # one layer only


def test_the_layer_grid_marks_what_stands_above_the_surface():
    heights = np.zeros((4, 4))
    heights[0, 0], heights[1, 1], heights[2, 2] = 0.05, 0.057, 0.10
    grid = layer_grid(heights, 0.05, 0.008)
    assert grid[2, 2] == 1.0 and grid[0, 0] == 0.0 and grid[1, 1] == 0.0 and grid[3, 3] == 0.0


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), fill=st.floats(0.0, 0.6), rows=st.integers(6, 14), cols=st.integers(6, 16),
       size=st.sampled_from([0.03, 0.04, (0.05, 0.03), (0.03, 0.05)]))
def test_admissible_positions_fast_equals_reference(seed, fill, rows, cols, size):
    grid = random_occupancy(seed, (rows, cols), fill)
    dy, dx = (3, 3) if size == 0.03 else (4, 4) if size == 0.04 else (round(size[1] / RES), round(size[0] / RES))
    admissible = np.random.default_rng(seed + 1).random((rows - dy + 1, cols - dx + 1)) < 0.7
    fast = plan_placement(grid, RES, size, admissible=admissible)
    assert fast == plan_placement_reference(grid, RES, size, admissible=admissible)
    if fast is not None:
        assert admissible[fast.goal_cell] and admissible[fast.start_cell]
    with pytest.raises(ValueError, match="admissible"):
        plan_placement(grid, RES, size, admissible=admissible[:-1])


def test_the_layered_reference_packer_fills_two_layers_of_cylinders():
    stream = [Footprint.circle(0.06)] * 50
    one = reference_pack(stream, box=BoxGeometry(0.305, 0.245), resolution=RES)
    two = reference_pack(stream, box=BoxGeometry(0.305, 0.245), resolution=RES,
                         layering=Layering(0.125, 2, 0.06), item_heights_m=[0.06] * 50)
    assert one.placed == 20
    assert two.placed == 40 and two.layers == (0,) * 20 + (1,) * 20
    # Each cylinder of layer 1 stands right on one of layer 0.
    assert [p.goal_cell for p in two.placements[20:]] == [p.goal_cell for p in two.placements[:20]]
    with pytest.raises(ValueError, match="item_heights_m"):
        reference_pack(stream, box=BoxGeometry(0.305, 0.245), resolution=RES,
                       layering=Layering(0.125, 2, 0.06))


class ScriptedHeights(FusedHeightmap):
    """A fused height map fed per-frame heights directly (the deprojection is tested on rendered frames)."""

    def __init__(self, frames, **kwargs):
        super().__init__(box=BoxGeometry(0.04, 0.02), max_height_m=0.15, **kwargs)
        self._frames = iter(frames)

    def frame_heights(self, frame, box_in_robot, still=None):
        heights, high = next(self._frames)
        return np.array(heights, dtype=float), np.array(high, dtype=bool)


def test_the_fused_height_map_follows_changes_and_rejects_transients():
    nope = [[False] * 4] * 2
    floor = [[0.0] * 4] * 2
    item = [[0.0, 0.05, 0.05, np.nan]] * 2
    flat = [[0.05] * 4] * 2
    fused = ScriptedHeights([(floor, nope)] * 3 + [(item, nope)] * 3 + [(flat, nope), (floor, nope)]
                            + [(item, [[True, False, False, False]] * 2)] + [(item, nope)])
    assert fused.update([None] * 3, None).static
    assert np.all(fused.heights == 0.0) and np.all(fused.confidence == 3)
    fused.update([None] * 3, None)  # an item came: three frames take the confidence down and replace it
    assert fused.heights[0, 1] == pytest.approx(0.05) and fused.confidence[0, 1] == 1
    assert fused.heights[0, 3] == 0.0 and fused.confidence[0, 3] == 3  # unseen: kept
    # Everything 5 cm up in one frame, down again in the next: transient, not fused.
    update = fused.update([None] * 2, None)
    assert not update.static and update.transient.all()
    assert fused.heights[0, 1] == pytest.approx(0.05) and fused.confidence[0, 1] == 1
    update = fused.update([None], None)  # an arm over cell (0, 0)
    assert not update.static and update.transient[0, 0] and not update.transient[0, 1]
    assert fused.confidence[0, 1] == 2
    # The occupancy grid's transient cells are left out too.
    given = np.zeros((2, 4), dtype=bool)
    given[1, 2] = True
    update = fused.update([None], None, given)
    assert not update.static and update.transient[1, 2] and fused.confidence[1, 2] == 2 and fused.confidence[0, 2] == 3


def test_a_cell_on_an_items_side_is_not_a_change():
    """One cell whose highest point jumps between frames (an item's side seen edge-on) is not transient;
    the check of the check: the same jump over a 3 x 3 patch is."""
    nope = [[False] * 4] * 2
    one = np.zeros((2, 4))
    one[0, 1] = 0.04
    fused = ScriptedHeights([(np.zeros((2, 4)), nope), (one, nope)])
    assert fused.update([None] * 2, None).static
    patch = np.full((2, 4), 0.04)
    fused = ScriptedHeights([(np.zeros((2, 4)), nope), (patch, nope)])
    assert not fused.update([None] * 2, None).static


def test_finger_plates_below_the_wall_tops_are_put_down_inside_the_walls():
    diagonal = np.array([1.0, 1.0]) / np.sqrt(2.0)
    # A 6 cm cylinder 2 mm off the +y wall: the diagonal plates' far corners reach 1.8 mm past its rim,
    # and 2 mm off the wall it goes back 1.8 mm.
    shift = plates_inside_walls(np.array([0.10, 0.245 - 0.032]), diagonal, 0.03, 0.005, 0.010, (0.305, 0.245), 0.002)
    assert shift == pytest.approx([0.0, (0.245 - 0.0318198 - 0.002) - (0.245 - 0.032)], abs=1e-6)
    # Far enough already: no shift. Plates across a carton along y, its length along x: the y walls only.
    assert plates_inside_walls(np.array([0.10, 0.12]), diagonal, 0.03, 0.005, 0.010, (0.305, 0.245), 0.002) is None
    across = plates_inside_walls(np.array([0.051, 0.026]), np.array([0.0, 1.0]), 0.025, 0.005, 0.010,
                                 (0.305, 0.245), 0.002)
    assert across == pytest.approx([0.0, 0.032 - 0.026])


def test_exp_layers_checks_pass_good_runs_and_fail_broken_ones():
    tool = load_tool("exp_layers")
    layers = [{"layer": 0, "placements": 20, "placement_success": 20, "items_in_box": 20},
              {"layer": 1, "placements": 18, "placement_success": 18, "items_in_box": 18}]
    good = {"items_in_box": 38, "items_upright": 38, "items_placed_robot": 38, "greedy_items": 40,
            "fill_vs_greedy": 0.95, "dropped": 0, "max_final_tilt_deg": 0.1, "placements": 38,
            "placement_success": 38, "layers": layers}
    runs = {"cartons": [{"ok": True, "summary": good}], "cylinders": [{"ok": True, "summary": good}]}
    assert all(tool.acceptance(runs).values())
    low = {**good, "items_in_box": 35, "items_upright": 35, "items_placed_robot": 35, "fill_vs_greedy": 0.875}
    checks = tool.acceptance({"cartons": [{"ok": True, "summary": low}], "cylinders": [{"ok": True, "summary": low}]})
    assert checks["two layers of cartons: fill_vs_greedy >= 0.95 in every run"] is False
    assert checks["stacked cylinders: >= 90 % of two full layers in every run"] is False
    for broken in ({**good, "dropped": 1}, {**good, "max_final_tilt_deg": 6.0}, {**good, "items_upright": 37}):
        checks = tool.acceptance({"cartons": [{"ok": True, "summary": good}],
                                  "cylinders": [{"ok": True, "summary": broken}]})
        assert checks["every item settled upright (tilt < 5 deg), none toppled or pushed off its layer"] is False
    # 37 of 38 placements (97 %) pass the run's check; its miss on layer 1 (17 of 18, 94 %) fails the layers'.
    missed = {**good, "placement_success": 37, "layers": [layers[0], {**layers[1], "placement_success": 17}]}
    checks = tool.acceptance({"cartons": [{"ok": True, "summary": missed}],
                              "cylinders": [{"ok": True, "summary": good}]})
    assert checks["placement success >= 95 % in every run"] is True
    assert checks["every layer's placements >= 95 % successful in every run"] is False
    # A failed run, or none, is not measured (which fails the tool as a miss does).
    assert all(v is None for v in tool.acceptance({"cartons": [{"ok": False, "summary": None}],
                                                   "cylinders": []}).values())


# ----- the support along the slide, and the hand's body over what stands -----

#: The height map [mm] a planner saw before a carton slid off the tops below it (tests/test_layer_run.py's
#: small box, seed 0, mujoco 4.2.0): layer 0 holds three cartons, layer 1 two; a 6 cm carton comes next.
#: Row 6 reads 14-15 mm where a carton's edge covers 0.3 mm of it, and the floor shows at rows 7-11 of
#: columns 0-6, between the cartons of layer 0.
SLID_OFF_MM = [
    [102, 102, 102, 101, 101, 102, 101, 101, 102, 102, 101, 103, 102, 101, 102, 102, 102, 102, 0, 2],
    [101, 101, 101, 102, 102, 102, 102, 102, 102, 102, 102, 102, 101, 101, 103, 102, 101, 101, 0, 2],
    [102, 102, 102, 102, 102, 102, 102, 101, 102, 102, 102, 102, 102, 101, 102, 102, 102, 102, 1, 2],
    [102, 102, 102, 102, 102, 102, 102, 102, 102, 102, 102, 102, 102, 101, 102, 102, 103, 102, 1, 3],
    [102, 102, 102, 102, 102, 102, 102, 102, 102, 103, 101, 102, 102, 101, 102, 102, 101, 103, 0, 2],
    [102, 102, 102, 102, 102, 102, 102, 102, 102, 51, 51, 52, 51, 51, 51, 51, 52, 51, 1, 2],
    [51, 51, 51, 51, 51, 51, 51, 51, 51, 40, 15, 14, 15, 15, 14, 15, 3, 2, 2, 3],
    [2, 2, 2, 3, 2, 2, 3, 51, 52, 52, 52, 52, 52, 53, 52, 53, 52, 2, 2, 2],
    [2, 2, 2, 2, 2, 2, 2, 51, 52, 52, 52, 52, 52, 52, 52, 52, 52, 2, 3, 3],
    [2, 2, 2, 3, 2, 2, 2, 51, 52, 52, 52, 52, 52, 52, 52, 52, 52, 2, 3, 2],
    [2, 2, 2, 2, 2, 2, 2, 50, 52, 52, 52, 52, 52, 52, 52, 52, 52, 2, 2, 2],
    [2, 3, 2, 2, 2, 3, 3, 50, 52, 52, 52, 52, 52, 52, 52, 52, 52, 2, 3, 3],
]
#: The task's options of Alg. 1 (scenes/default.toml's additions).
TASK_OPTIONS = dict(clear_sweep=True, near_start=True, push_back_cells=2)


def area_share_supported(heights, surface_m, centre_xy, extent_xy, tolerance_m=0.008):
    """The oracle: the share of a rectangle's area (centred at ``centre_xy``) over cells within the tolerance
    of the surface, computed cell by cell from the overlap areas."""
    x0, x1 = centre_xy[0] - extent_xy[0] / 2, centre_xy[0] + extent_xy[0] / 2
    y0, y1 = centre_xy[1] - extent_xy[1] / 2, centre_xy[1] + extent_xy[1] / 2
    rows, cols = heights.shape
    edges_x, edges_y = np.arange(cols + 1) * RES, np.arange(rows + 1) * RES
    over_x = np.clip(np.minimum(edges_x[1:], x1) - np.maximum(edges_x[:-1], x0), 0.0, None)
    over_y = np.clip(np.minimum(edges_y[1:], y1) - np.maximum(edges_y[:-1], y0), 0.0, None)
    area = np.outer(over_y, over_x)
    return float(area[np.abs(heights - surface_m) <= tolerance_m].sum() / (extent_xy[0] * extent_xy[1]))


def slide_samples(start, end, step_m=0.001):
    n = max(1, int(np.ceil(np.hypot(end[0] - start[0], end[1] - start[1]) / step_m)))
    return [(start[0] + (end[0] - start[0]) * k / n, start[1] + (end[1] - start[1]) * k / n) for k in range(n + 1)]


def test_the_slide_on_a_layer_keeps_its_support_from_the_start_to_its_predicted_end():
    heights = np.array(SLID_OFF_MM) / 1000.0
    floor = (heights > 0.008).astype(float)
    layering = Layering(fill_height_m=0.10, max_layers=2, layer_step_m=0.05)
    planned = plan_on_layers(floor, heights, RES, Footprint.rectangle(*CARTON), 0.05, layering, **TASK_OPTIONS)
    assert planned is not None and planned.layer == 1 and planned.surface_m == pytest.approx(0.052, abs=0.001)
    placement, slide = planned.placement, planned.slide
    extent = Footprint.rectangle(*CARTON).extent_in_box(placement.yaw_rad)
    # The whole way, measured on the map's cells by area: at least three quarters on the layer's tops.
    for xy in slide_samples(placement.start_xy, slide.end_xy):
        assert area_share_supported(heights, planned.surface_m, xy, extent) >= 0.75 - 1e-9, xy
    # Here the slide along -x meets nothing standing before it would leave the tops: it is bounded there,
    # at the goal, short of where the carton would meet the wall (over the floor between the cartons below).
    assert placement.direction == (-1.0, 0.0) and slide.bounded and slide.bounded_axes == (0,)
    assert slide.end_xy == pytest.approx(placement.goal_xy)
    assert slide.contact_end_xy[0] < slide.end_xy[0] - 0.05


def test_the_unbounded_slide_of_that_plan_would_leave_the_support():
    """The check of the check: the slide as planned before the support held along it went on to the
    contact (the wall), with 40 % of the carton on the tops."""
    heights = np.array(SLID_OFF_MM) / 1000.0
    floor = (heights > 0.008).astype(float)
    layering = Layering(fill_height_m=0.10, max_layers=2, layer_step_m=0.05)
    planned = plan_on_layers(floor, heights, RES, Footprint.rectangle(*CARTON), 0.05, layering, **TASK_OPTIONS)
    extent = Footprint.rectangle(*CARTON).extent_in_box(planned.placement.yaw_rad)
    shares = [area_share_supported(heights, planned.surface_m, xy, extent)
              for xy in slide_samples(planned.placement.start_xy, planned.slide.contact_end_xy)]
    assert min(shares) == pytest.approx(0.40, abs=0.02)


def test_a_slide_that_would_cross_a_gap_in_the_layer_is_not_made():
    # Tops 5 cm high over 10 rows x 24 columns, a gap 3 columns wide at columns 8-10; a square 10 x 10 cm
    # carton (one orientation).
    heights = np.full((10, 24), 0.05)
    heights[:, 8:11] = 0.0
    floor = np.ones_like(heights)
    layering = Layering(fill_height_m=0.12, max_layers=2, layer_step_m=0.05)
    square = (0.10, 0.10)
    ok = supported_subgrids(heights, 0.05, square, RES, SupportRule(), circle=False)
    assert ok[0, 0] and ok[0, 10] and not ok[0, 8]  # the goal and its start stand; half-way they would not
    options = dict(TASK_OPTIONS, clear_sweep=False)
    # Alg. 1 alone, the support checked at the goal and the start only, slides from (0, 10) to (0, 0) ...
    alone = plan_placement(layer_grid(heights, 0.05, 0.008), RES, square, admissible=ok, **options)
    assert (alone.goal_cell, alone.start_cell) == ((0, 0), (0, 10))
    shares = [area_share_supported(heights, 0.05, xy, square) for xy in slide_samples(alone.start_xy, alone.goal_xy)]
    assert min(shares) == pytest.approx(0.70)  # ... 30 % over the gap half-way
    # With the support along the slide, the carton goes down on its goal without that slide.
    for these in (options, TASK_OPTIONS):
        planned = plan_on_layers(floor, heights, RES, Footprint.rectangle(*square), 0.05, layering, **these)
        assert planned.placement.goal_cell == planned.placement.start_cell == (0, 0)
        assert planned.placement.direction is None and planned.slide.end_xy == planned.placement.goal_xy


def test_the_hand_keeps_a_carton_off_the_floor_beside_a_stack_of_two():
    from cobot_fill.strategy.hand import HandOutline, hand_clear_subgrids

    # A small box (12 x 20 cells): two cartons stacked over rows 0-5 of columns 0-17 (10 cm high), the
    # floor free over rows 6-11. A 5 cm carton held 17 mm below its top: the hand's body 88 mm up.
    heights = np.zeros((12, 20))
    heights[0:6, 0:18] = 0.10
    floor = (heights > 0.008).astype(float)
    hand = HandOutline(0.05 - 0.017 + 0.055)
    layering = Layering(fill_height_m=0.10, max_layers=2, layer_step_m=0.05)
    footprint = Footprint.rectangle(*CARTON)
    clear = hand_clear_subgrids(heights, 0.0, CARTON, RES, hand, ((0.0, 1.0),))  # fingers along y
    assert not clear[6].any()  # the body, 9 cm either side of the carton's centre along y, over the stack
    assert plan_on_layers(floor, heights, RES, footprint, 0.05, layering, hand=hand, **TASK_OPTIONS) is None
    # Without the hand's body the floor beside the stack takes the carton (the check of the check).
    bare = plan_on_layers(floor, heights, RES, footprint, 0.05, layering, **TASK_OPTIONS)
    assert bare is not None and bare.layer == 0 and bare.placement.goal_cell[0] == 6
    # A stack of one (5 cm) leaves the hand 38 mm above it: the floor is fine.
    heights[0:6, 0:18] = 0.05
    low = plan_on_layers((heights > 0.008).astype(float), heights, RES, footprint, 0.05, layering, hand=hand,
                         **TASK_OPTIONS)
    assert low is not None and low.layer == 0 and low.placement.goal_cell[0] == 6


def test_where_an_item_may_stand_between_positions_and_against_the_walls():
    from cobot_fill.strategy.layers import supported_at

    standing = np.ones((3, 11), dtype=bool)  # positions of a 6 x 10 subgrid on an 8 x 20 grid
    standing[1, 4] = False
    size = (6, 10)
    assert supported_at(standing, size, RES, (0.05, 0.03))  # position (0, 0) itself
    assert not supported_at(standing, size, RES, (0.09, 0.04))  # position (1, 4) itself
    assert not supported_at(standing, size, RES, (0.095, 0.045))  # between (1, 4) and (2, 5): both needed
    assert supported_at(standing, size, RES, (0.095, 0.045), nearest=True)  # nearest: (2, 5)
    assert supported_at(standing, size, RES, (0.045, 0.03))  # a 9 cm carton against the -x wall: position (0, 0)
    assert not supported_at(np.zeros((0, 0), dtype=bool), size, RES, (0.05, 0.03))


def test_a_diagonal_slide_is_bounded_on_the_axis_that_leaves_the_support():
    from cobot_fill.strategy import Placement
    from cobot_fill.strategy.layers import supported_slide

    grid = np.zeros((20, 20))
    standing = np.ones((11, 11), dtype=bool)
    standing[:, :3] = False  # the support ends 3 positions from the -x wall; along -y it reaches the wall
    placement = Placement((5, 5), (8, 8), (0.10, 0.10), (0.13, 0.13), (-1 / np.sqrt(2), -1 / np.sqrt(2)), (10, 10))
    slide = supported_slide(grid, standing, RES, placement, (0.10, 0.10), circle=False)
    assert slide.bounded_axes == (0,)
    assert slide.end_xy == pytest.approx((0.08, 0.05)) and slide.contact_end_xy == pytest.approx((0.05, 0.05))
    # The task's end found on the finer map is moved back to the edge on that axis only (the goal far away).
    from cobot_fill.task.slide_end import within_standing as _within_standing

    far = (0.0, 0.0)
    assert _within_standing((0.051, 0.052), placement.direction, slide, far, 1.0)[0] == pytest.approx((0.08, 0.052))
    assert _within_standing((0.09, 0.06), placement.direction, slide, far, 1.0)[0] == pytest.approx((0.09, 0.06))
    # Nor past the goal's reach, on any axis of the slide: the goal at (0.10, 0.10), 7.5 mm of reach.
    near, bounded = _within_standing((0.051, 0.052), placement.direction, slide, placement.goal_xy, 0.0075)
    assert near == pytest.approx((0.0925, 0.0925)) and bounded
    assert _within_standing((0.097, 0.099), placement.direction, None, placement.goal_xy, 0.0075) == (
        (0.097, 0.099), False)  # within its reach, no support bound: kept, not bounded


def test_the_hands_outline_covers_every_cell_it_overlaps():
    """The offsets of the cells under the hand's body against the exact overlap of the rectangle with each
    cell: nothing the outline covers by more than a quarter of a cell is missed, and nothing it does not
    touch is taken, for odd and even subgrids and axis-aligned and diagonal finger axes."""
    from cobot_fill.strategy.hand import HandOutline, body_offsets

    hand = HandOutline(0.09)

    import cv2

    def overlap(cell_x0, cell_y0, centre, axis):
        """The share of the cell's square inside the rectangle, exactly (OpenCV's convex intersection)."""
        a, n = np.array(axis), np.array([-axis[1], axis[0]])
        corners = [np.array(centre) + sa * hand.length_m / 2 * a + sn * hand.width_m / 2 * n
                   for sa, sn in ((1, 1), (1, -1), (-1, -1), (-1, 1))]
        cell = [(cell_x0, cell_y0), (cell_x0 + RES, cell_y0), (cell_x0 + RES, cell_y0 + RES), (cell_x0, cell_y0 + RES)]
        area, _ = cv2.intersectConvexConvex(np.array(corners, np.float32) * 1000, np.array(cell, np.float32) * 1000)
        return area / (RES * 1000) ** 2

    for axis in ((0.0, 1.0), (1.0, 0.0), (np.sqrt(0.5), -np.sqrt(0.5)), (np.sqrt(0.5), np.sqrt(0.5))):
        for on_corner in ((False, False), (True, True), (True, False)):
            offsets = {tuple(o) for o in body_offsets(RES, axis, hand, centre_on_corner=on_corner)}
            centre = (0.0 if on_corner[0] else RES / 2, 0.0 if on_corner[1] else RES / 2)  # in cell (0, 0)
            for dr in range(-12, 13):
                for dc in range(-12, 13):
                    covered = overlap(dc * RES, dr * RES, centre, axis)
                    if covered > 0.25 * 0.25:  # more than a quarter-cell corner: taken
                        assert (dr, dc) in offsets, (axis, on_corner, dr, dc, covered)
                    if covered < 1e-9:  # outside, or touched along an edge only
                        assert (dr, dc) not in offsets, (axis, on_corner, dr, dc)


# ----- unseen cells (NaN on the height map) -----

def test_an_unseen_cell_neither_supports_nor_stands_above_a_layer():
    """Unseen, a cell is free at every layer (nothing known stands there) but supports none of them; the
    surfaces are the seen heights'."""
    from cobot_fill.strategy.support import standing_above, supporting

    heights = np.array([[0.05, np.nan, 0.10, 0.0]])
    assert supporting(heights, 0.05, 0.008).tolist() == [[True, False, False, False]]
    assert standing_above(heights, 0.05, 0.008).tolist() == [[False, False, True, False]]
    assert layer_grid(heights, 0.05, 0.008).tolist() == [[0.0, 0.0, 1.0, 0.0]]
    assert surfaces(heights, 0.008) == pytest.approx([0.0, 0.05, 0.10])


def test_unseen_cells_count_against_a_goals_support_as_the_floor_does():
    """On a carton's top, unseen columns lower the share as columns over the floor would: 2 of 10 (80 %)
    pass, 3 (70 %) do not. Over unseen cells alone nothing is supported above the floor; on the floor,
    everything is."""
    rule = SupportRule()
    for unseen_cols, supported in ((2, True), (3, False)):
        heights, over_floor = one_carton_top(), one_carton_top()
        heights[0:6, 10 - unseen_cols:10] = np.nan
        over_floor[0:6, 10 - unseen_cols:10] = 0.0
        share = support_share(heights, 0.05, CARTON, RES, circle=False, tolerance_m=0.008)
        assert share[0, 0] == pytest.approx(1 - unseen_cols / 10)
        ok = supported_subgrids(heights, 0.05, CARTON, RES, rule, circle=False)
        assert ok[0, 0] == supported
        np.testing.assert_array_equal(ok, supported_subgrids(over_floor, 0.05, CARTON, RES, rule, circle=False))
    unseen = np.full((24, 30), np.nan)
    assert not supported_subgrids(unseen, 0.05, CARTON, RES, rule, circle=False).any()
    assert not centre_over_support(unseen, 0.05, (0, 0), CARTON, RES, circle=False, tolerance_m=0.008)
    assert supported_subgrids(unseen, 0.0, CARTON, RES, rule, circle=False).all()


def test_a_layer_is_planned_on_what_was_seen_of_it():
    """A full floor and a carton's top seen among unseen cells: the next carton goes on that top; with the
    top unseen too, the box is full for it."""
    heights = np.full((24, 30), np.nan)
    heights[0:6, 0:10] = 0.05
    floor = np.ones((24, 30))
    layering = Layering(fill_height_m=0.12, max_layers=2, layer_step_m=0.05)
    planned = plan_on_layers(floor, heights, RES, Footprint.rectangle(*CARTON), 0.05, layering)
    assert planned is not None and planned.layer == 1 and planned.placement.goal_cell == (0, 0)
    heights[0:6, 0:10] = np.nan
    assert plan_on_layers(floor, heights, RES, Footprint.rectangle(*CARTON), 0.05, layering) is None


def test_a_goal_the_plan_says_the_item_will_not_reach_is_passed_over(monkeypatch):
    """plan_reachable_place asks Alg. 1 again without a goal whose item would end farther than the tolerance
    (less its margin) from it (a slide bounded before its goal); when no goal is reached it keeps the first
    plan, after 4 tries (the paper's pipeline, ``additions.retarget_goals`` off), or the nearest after 8."""
    from types import SimpleNamespace

    import cobot_fill.task.place_plan as place_plan

    calls = []

    def fake_plan(grid, context, held, *, excluded_goals=(), **kwargs):
        calls.append(tuple(excluded_goals))
        k = len(excluded_goals)
        goal = (0.05 + 0.06 * k, 0.05)
        ends = (goal[0] + (0.10 - 0.005 * (k == 5) if k < reached_at else 0.005), goal[1])
        placement = SimpleNamespace(goal_xy=goal, goal_cell=(0, k), size_rc=(6, 6))
        return grid, SimpleNamespace(expected_xy_b=ends, placement=placement, layer=1)

    monkeypatch.setattr(place_plan, "plan_place", fake_plan)
    for retarget, tries, kept in ((False, place_plan.REACH_TRIES_WITHOUT_RETARGET, 0),
                                  (True, place_plan.REACH_TRIES, 5)):
        context = SimpleNamespace(goal_tolerance_m=0.015, retarget_goals=retarget, layering=object())
        reached_at = 2
        calls.clear()
        _, plan = place_plan.plan_reachable_place(None, context, None)
        assert plan.placement.goal_cell == (0, 2) and calls[-1] == (((0, 0), (6, 6)), ((0, 1), (6, 6)))
        calls.clear()
        reached_at = 99  # no goal reached: the first plan, or the nearest (goal 5 ends 5 mm nearer)
        _, plan = place_plan.plan_reachable_place(None, context, None)
        assert plan.placement.goal_cell == (0, kept) and len(calls) == tries
