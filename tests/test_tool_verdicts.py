"""The tools' exit codes (``cobot_fill/experiments/verdicts.py``): each tool that prints targets exits 0 when
every one passes and 1 on a missed target or on one it could not measure, in text and in ``--json`` mode.
No simulation runs: each tool's measuring functions are replaced by canned results."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import load_tool

from cobot_fill.experiments.runs import RunRecord
from cobot_fill.experiments.verdicts import at_least, at_most, every, exit_code, label, over_runs, report_verdicts

MODES = pytest.mark.parametrize("json_mode", [False, True], ids=["text", "json"])


def run(tool, argv: list[str], json_mode: bool, capsys) -> tuple[int, str]:
    """(exit code, stdout) of ``tool.main(argv)`` (with ``--json`` in JSON mode; its stdout must parse)."""
    code = tool.main([*argv, "--json"] if json_mode else argv)
    out = capsys.readouterr().out
    if json_mode:
        json.loads(out)
    return code, out


def verdicts_in(out: str, json_mode: bool, key: str = "targets") -> dict:
    """The verdicts a run printed: name -> True / False / None."""
    if json_mode:
        return json.loads(out)[key]
    names = {"PASS": True, "FAIL": False, "NOT MEASURED": None}
    found = {}
    for line in out.splitlines():
        for word, verdict in names.items():
            if line.startswith(f"  {word}  "):
                found[line.removeprefix(f"  {word}  ")] = verdict
    return found


def record(seed: int, summary: dict | None, variant: dict | None = None) -> RunRecord:
    return RunRecord(run_id=f"r{seed}", variant=variant or {"seed": str(seed)}, seed=seed, overrides=[],
                     ok=summary is not None, error=None if summary is not None else "RuntimeError: boom", wall_s=1.0,
                     summary=summary)


# ----- the shared helper -----

def test_the_verdicts_helper_is_three_valued_and_passes_only_when_every_check_passes(capsys):
    assert [label(v) for v in (True, False, None)] == ["PASS", "FAIL", "NOT MEASURED"]
    assert exit_code({"a": True, "b": True}) == 0
    assert exit_code({"a": True, "b": False}) == 1 and exit_code({"a": True, "b": None}) == 1
    assert exit_code({}) == 1  # nothing checked is nothing passed
    assert at_most(1.0, 2.0) is True and at_most(3.0, 2.0) is False
    assert at_most(None, 2.0) is None and at_most(float("nan"), 2.0) is None and at_most(float("inf"), 2.0) is False
    assert at_least(3.0, 2.0) is True and at_least(None, 2.0) is None
    assert every([True, True]) is True and every([True, None]) is None and every([None, False]) is False
    assert every([]) is None
    assert over_runs([1, 2], lambda v: v > 0) is True and over_runs([], lambda v: v > 0) is None
    assert over_runs([1, 2], lambda v: v > 0, complete=False) is None
    assert over_runs([1, -2], lambda v: v > 0, complete=False) is False  # a measured miss is a miss
    assert report_verdicts({"x": True, "y": None}, json_mode=False) == 1
    assert capsys.readouterr().out == "  PASS  x\n  NOT MEASURED  y\n"
    assert report_verdicts({"x": True}, json_mode=True) == 0 and capsys.readouterr().out == ""
    # numpy's figures and truths (np.bool_ is neither True nor False by identity) keep their verdicts.
    assert at_most(np.float64(3.0), 2.0) is False and at_least(np.float32(3.0), 2.0) is True
    assert at_most(np.float32("nan"), 2.0) is None
    assert every([np.bool_(True), np.bool_(False)]) is False and every([np.bool_(True)]) is True
    assert exit_code({"a": np.bool_(True)}) == 0 and exit_code({"a": np.bool_(False)}) == 1


# ----- tools/bench_scenario.py -----

def scenario_costs(name: str, *, ratio: float = 1.5, logging_cost: float = 0.02, **changes) -> dict:
    return {**_scenario_costs(name, ratio, logging_cost), **changes}


def _scenario_costs(name: str, ratio: float, logging_cost: float) -> dict:
    return {"scenario": name, "end_reason": "box full", "items_placed_robot": 20, "items_placed_human": 0,
            "items_in_box": 20, "capacity": 20, "fill_ratio": 1.0, "failures": {}, "placement_success": 20,
            "placements": 20, "torque_within_limits": True, "pauses": {"count": 0}, "reflexes": 0,
            "peak_human_contact_force_n": None, "human_contact_ticks": 0, "sim_time_s": 400.0,
            "safety_within_limits": True, "ssm_least_margin_m": 0.05, "ssm_least_margin_at": (1.0, 0.7, 0.3),
            "wall_time_s": 20.0, "wall_times_s": [20.0], "real_time_factor": 20.0,
            "cycle_time_mean_s": 10.0, "wall_time_share": {"physics": 1.0 / ratio}, "wall_over_physics": ratio,
            "cost_per_tick_us": {"physics": 30.0, "recording": 1.0}, "camera_renders": 100,
            "recorded": {"wall_time_s": 21.0, "real_time_factor": 19.0, "wall_times_s": [21.0],
                         "same_outcome": True, "rrd_mb": 10.0, "logging_cost": logging_cost}}


def pose_summary(seed: int, *, placed: int = 20, cycle: float = 10.0, torque: bool = True) -> dict:
    return {"seed": seed, "items_placed": placed, "capacity": 20, "fill_ratio": placed / 20,
            "placement_success": placed, "placements": placed, "torque_within_limits": torque, "failures": {},
            "acceptable": placed == 20, "cycle_time_mean_s": cycle, "real_time_factor": 12.0}


@MODES
def test_bench_scenario_exits_1_on_a_missed_target_and_on_targets_it_did_not_measure(monkeypatch, capsys, json_mode):
    tool = load_tool("bench_scenario")
    slow, pose, broken = set(), {}, {}
    monkeypatch.setattr(tool, "scenario_costs", lambda name, workdir, repeats=2: scenario_costs(
        name, ratio=2.5 if name in slow else 1.5, **broken.get(name, {})))
    monkeypatch.setattr(tool, "random_pose_run", lambda seed: pose_summary(seed, **pose.get(seed, {})))
    args = ["--seeds", "2", "--repeats", "1"]
    code, out = run(tool, args, json_mode, capsys)
    checks = verdicts_in(out, json_mode)
    assert code == 0 and len(checks) == 15 and all(v is True for v in checks.values())
    slow.add("autonomous")  # 2.5 > 1.6
    code, out = run(tool, args, json_mode, capsys)
    assert code == 1 and verdicts_in(out, json_mode)["autonomous: wall time / mj_step time <= 1.6"] is False
    slow.clear()
    for seed_changes, name in (({"placed": 19}, "random poses: 20/20, every placement a success, at every pose"),
                               ({"torque": False}, "random poses: the whole run's torque within Franka's limits, "
                                                   "at every pose"),
                               ({"cycle": 15.0}, "random poses: mean cycle time <= 12 s")):
        pose[1] = seed_changes
        code, out = run(tool, args, json_mode, capsys)
        assert code == 1 and verdicts_in(out, json_mode)[name] is False, name
    pose.clear()
    for name, changes, check in (("collaborative", {"human_contact_ticks": 3}, "no contact with the human"),
                                 ("collaborative", {"ssm_least_margin_m": -0.1},
                                  "separation >= S_p at the arm's speed all along (ground truth)"),
                                 ("busy_human", {"safety_within_limits": False}, "ISO/TS 15066 forces within limits")):
        broken[name] = changes
        code, out = run(tool, args, json_mode, capsys)
        assert code == 1 and verdicts_in(out, json_mode)[f"{name}: {check}"] is False, check
        broken.clear()
    # The user's run: one scenario, no random pose. Nothing missed, but most of the list not measured.
    code, out = run(tool, ["--scenarios", "autonomous", "--seeds", "0", "--repeats", "1"], json_mode, capsys)
    checks = verdicts_in(out, json_mode)
    assert code == 1 and len(checks) == 15
    assert checks["autonomous: wall time / mj_step time <= 1.6"] is True
    for name in ("collaborative: wall time / mj_step time <= 2", "collaborative: recording costs <= 10 %",
                 "busy_human: ISO/TS 15066 forces within limits",
                 "random poses: 20/20, every placement a success, at every pose",
                 "random poses: mean cycle time <= 12 s"):
        assert checks[name] is None


# ----- tools/bench_control.py -----

def control_figures(**changes) -> dict:
    figures = {"ticks": 10_000, "controller_tick_median_us": 18.0, "controller_tick_p99_us": 36.0,
               "compute_all_terms_median_us": 3.4, "compute_all_terms_p99_us": 5.0,
               "tick_over_compute_all_terms": 18.0 / 3.4, "tick_p99_over_median": 2.0, "command_median_us": 1.0,
               "mj_step_median_us": 13.0, "mj_step_p99_us": 20.0, "closed_loop_real_time_factor": 25.0,
               "contacts_mean": 8.0, "pressing_force_z_n": -20.0, "adaptation_update_median_us": 0.2,
               "adaptation_update_p99_us": 0.5, "adaptation_direction_change_median_us": 2.0,
               "slide_real_time_factor": 16.0, "slide_sim_s": 5.0, "slide_outcome": "contact [0]",
               "tick_breakdown_us": {"controller_tick": 16.0}, "machine": "test"}
    return {**figures, **changes}


@MODES
def test_bench_control_exits_1_on_a_missed_target_and_on_a_target_it_could_not_measure(monkeypatch, capsys, json_mode):
    tool = load_tool("bench_control")
    figures = {}
    monkeypatch.setattr(tool, "measure", lambda seconds: control_figures(**figures))
    code, out = run(tool, [], json_mode, capsys)
    checks = verdicts_in(out, json_mode)
    assert code == 0 and len(checks) == 5 and all(v is True for v in checks.values())
    figures.update(closed_loop_real_time_factor=15.0)  # target 20
    code, out = run(tool, [], json_mode, capsys)
    assert code == 1 and verdicts_in(out, json_mode)["closed-loop real-time factor >= 20"] is False
    figures.clear()
    figures.update(tick_p99_over_median=4.0)  # target 3
    code, out = run(tool, [], json_mode, capsys)
    assert code == 1 and verdicts_in(out, json_mode)["controller tick: p99 <= 3 x its median"] is False
    figures.clear()
    # The slide's setup (its pick) failed: the slide's real-time factor was not measured.
    figures.update(slide_real_time_factor=None, slide_sim_s=0.0, slide_outcome="not measured: the setup's pick failed")
    code, out = run(tool, [], json_mode, capsys)
    checks = verdicts_in(out, json_mode)
    assert code == 1 and checks["slide with contact: real-time factor >= 15"] is None
    assert sum(v is True for v in checks.values()) == 4


# ----- tools/bench_perception.py -----

@MODES
def test_bench_perception_exits_1_on_a_missed_target_and_with_no_frame_timed(monkeypatch, capsys, json_mode):
    tool = load_tool("bench_perception")
    medians = {"render": 60.0, "deproject": 10.0, "aruco": 3.6, "box": 11.0, "grid": 1.7, "items": 4.2}

    def measure(frames):
        return {**{f"{k}_median_ms": (v if frames else None) for k, v in medians.items()}, "frames": frames}

    monkeypatch.setattr(tool, "measure", measure)
    code, out = run(tool, ["--frames", "3"], json_mode, capsys)
    checks = verdicts_in(out, json_mode)
    assert code == 0 and len(checks) == 4 and all(v is True for v in checks.values())
    medians["box"] = 25.0  # target 20
    code, out = run(tool, ["--frames", "3"], json_mode, capsys)
    assert code == 1 and verdicts_in(out, json_mode)["box: median <= 20 ms"] is False
    medians["box"] = 11.0
    code, out = run(tool, ["--frames", "0"], json_mode, capsys)
    checks = verdicts_in(out, json_mode)
    assert code == 1 and len(checks) == 4 and all(v is None for v in checks.values())


# ----- tools/bench_strategy.py -----

def strategy_cases(tool, *, fast_1cm_ms: float = 0.05, agree: bool = True) -> list[dict]:
    return [{"grid": f"{shape[0]}x{shape[1]}", "resolution_m": resolution, "fill_mode": mode, "fill": 0.3,
             "goal_cell": [0, 0], "reference_goal_cell": [0, 0] if agree else [1, 0], "agree": agree,
             "fast_median_ms": fast_1cm_ms if resolution == 0.01 else 1.0, "reference_median_ms": 30.0,
             "speedup": 30.0} for mode in tool.FILL_MODES for shape, resolution, _ in tool.GRIDS]


@MODES
def test_bench_strategy_exits_1_on_a_missed_target_and_on_a_case_it_did_not_measure(monkeypatch, capsys, json_mode):
    tool = load_tool("bench_strategy")
    cases = {"value": strategy_cases(tool)}
    monkeypatch.setattr(tool, "measure", lambda seed: cases["value"])
    code, out = run(tool, [], json_mode, capsys)
    checks = verdicts_in(out, json_mode)
    assert code == 0 and len(checks) == 5 and all(v is True for v in checks.values())
    cases["value"] = strategy_cases(tool, fast_1cm_ms=0.8)  # target 0.5 ms
    code, out = run(tool, [], json_mode, capsys)
    assert code == 1 and verdicts_in(out, json_mode)["fast on 24x36 at 10 mm, cells: median <= 0.5 ms"] is False
    cases["value"] = strategy_cases(tool, agree=False)
    code, out = run(tool, [], json_mode, capsys)
    agree = "fast and reference give the same placement on every grid"
    assert code == 1 and verdicts_in(out, json_mode)[agree] is False
    cases["value"] = strategy_cases(tool)[:-1]  # the last case missing
    code, out = run(tool, [], json_mode, capsys)
    checks = verdicts_in(out, json_mode)
    assert code == 1 and checks["fast on 240x360 at 1 mm, items: median <= 20 ms"] is None
    assert checks[agree] is None


# ----- tools/bench_sweep.py -----

@MODES
def test_bench_sweep_exits_1_on_a_missed_ratio_and_without_the_1_and_2_worker_passes(monkeypatch, capsys, json_mode):
    tool = load_tool("bench_sweep")
    walls = {1: 90.0, 2: 50.0}
    monkeypatch.setattr(tool, "one_pass", lambda workers, runs, items: {
        "workers": workers, "runs": runs, "wall_s": walls[workers], "run_wall_s_mean": 10.0, "run_wall_s_max": 11.0,
        "placements": 2 * runs})
    name = "wall time with 2 workers <= 0.6 x with 1"
    code, out = run(tool, [], json_mode, capsys)
    assert code == 0 and verdicts_in(out, json_mode) == {name: True}
    walls[2] = 60.0  # 0.67
    code, out = run(tool, [], json_mode, capsys)
    assert code == 1 and verdicts_in(out, json_mode) == {name: False}
    code, out = run(tool, ["--workers", "1"], json_mode, capsys)
    assert code == 1 and verdicts_in(out, json_mode) == {name: None}


def test_bench_sweep_stops_with_a_non_zero_exit_when_a_run_fails(monkeypatch):
    tool = load_tool("bench_sweep")

    class FakeRay:
        def init(self, **_):
            pass

        def shutdown(self):
            pass

    monkeypatch.setattr(tool, "import_ray", FakeRay)
    monkeypatch.setattr(tool, "run_specs", lambda specs, store, **_: [record(s.seed, None) for s in specs])
    with pytest.raises(SystemExit) as stopped:
        tool.main(["--runs", "2", "--workers", "1"])
    assert stopped.value.code not in (0, None)  # a message: Python exits 1


# ----- tools/eval_perception.py -----

def perception_figures(**changes) -> dict:
    pose = {"max_position_mm": 1.3, "mean_position_mm": 0.5, "max_angle_deg": 0.7, "missed": 0, "trials": 4}
    box = {**pose, "max_angle_deg": 0.2}
    belt = [{"kind": "cylinder 5 cm", "trials": 4, "missed": 0, "wrong_kind": 0, "max_size_mm": 1.7,
             "max_height_mm": 0.3, "max_center_mm": 1.0, "max_yaw_deg": 1.5}]
    scored = {"found": 10, "expected": 10, "wrong_kind": 0, "false_positives": 0, "max_center_mm": 1.4,
              "max_yaw_deg": 0.6, "scenes": 2}
    figures = {"aruco_no_noise": pose, "aruco_noise": pose, "box_no_noise": box, "box_noise": box,
               "aruco_not_found_cases": {"covered_found": False, "out_of_view_found": False},
               "box_half_out_of_view_found": False,
               "grid": {"min_correct": 0.976, "mean_correct": 0.99, "mean_unobserved": 0.003, "all_static": True,
                        "scenes": 4},
               "grid_removal": {"cells": 10, "min_before": 0.95, "max_after": 0.08},
               "grid_arm": {"static": False, "transient_cells": 80, "max_p_free_cells_under_arm": 0.5},
               "items": {"found": 32, "expected": 32, "false_positives": 0, "max_error_mm": 2.6, "scenes": 4},
               "belt_items": {"no_noise": belt, "noise": belt},
               "box_items": {"packed": scored, "scattered": scored},
               "contact_map": {"max_taken_outside_mm": 4.0, "max_free_inside_mm": 8.2, "scenes": 1},
               "heightmap": {"min_within_5mm": 0.96, "mean_within_5mm": 0.974, "mean_unseen": 0.005,
                             "all_static": True, "scenes": 1},
               "wall_time_s": 1.0}
    return {**figures, **changes}


@MODES
def test_eval_perception_exits_1_on_a_missed_target_and_on_a_figure_it_could_not_measure(monkeypatch, capsys,
                                                                                        json_mode):
    tool = load_tool("eval_perception")
    figures = {}
    monkeypatch.setattr(tool, "measure", lambda n, seed: perception_figures(**figures))
    code, out = run(tool, ["--trials", "4"], json_mode, capsys)
    checks = verdicts_in(out, json_mode)
    assert code == 0 and len(checks) == 13 and all(v is True for v in checks.values())
    slanted = [{**perception_figures()["belt_items"]["noise"][0], "max_yaw_deg": 2.5}]  # target 2 deg
    figures.update(belt_items={"no_noise": perception_figures()["belt_items"]["no_noise"], "noise": slanted})
    code, out = run(tool, ["--trials", "4"], json_mode, capsys)
    checks = verdicts_in(out, json_mode)
    name = "item at the pick station (noise): within 3 mm and 2 deg, none missed, every kind named"
    assert code == 1 and checks[name] is False
    figures.clear()
    figures.update(box_half_out_of_view_found=True)
    code, out = run(tool, ["--trials", "4"], json_mode, capsys)
    assert code == 1 and verdicts_in(out, json_mode)["box not found when half out of view"] is False
    figures.clear()
    figures.update(grid={**perception_figures()["grid"], "min_correct": float("nan")})
    code, out = run(tool, ["--trials", "4"], json_mode, capsys)
    checks = verdicts_in(out, json_mode)
    assert code == 1 and checks["occupancy grid: >= 95 % of cells correct in every scene"] is None
    assert sum(v is True for v in checks.values()) == 12


# ----- tools/exp_layers.py, exp_mixed.py, exp_safety.py (their Ray runs replaced) -----

def layers_summary(**changes) -> dict:
    layers = [{"layer": 0, "placements": 20, "placement_success": 20, "items_in_box": 20, "bound_items": 20,
               "fill_vs_bound": 1.0, "compactness": 0.8, "greedy_items": 20, "fill_vs_greedy": 1.0},
              {"layer": 1, "placements": 18, "placement_success": 18, "items_in_box": 18, "bound_items": 20,
               "fill_vs_bound": 0.9, "compactness": 0.7, "greedy_items": 20, "fill_vs_greedy": 0.9}]
    summary = {"items_in_box": 38, "items_upright": 38, "items_placed_robot": 38, "stream_items_in_box": 38,
               "bound_items": 40, "fill_vs_bound": 0.95, "gripper_bound_items": 40, "fill_vs_gripper_bound": 0.95,
               "bound_per_layer": [20, 20], "gripper_bound_per_layer": [20, 20], "greedy_items": 40,
               "fill_vs_greedy": 0.95, "dropped": 0, "max_final_tilt_deg": 0.1, "placement_success": 38,
               "placements": 38, "layers": layers, "torque_within_limits": True, "end_reason": "box full",
               "failures": {}, "wall_time_s": 100.0}
    return {**summary, **changes}


def fake_runs(monkeypatch, tool, summary_of) -> None:
    """``tool``'s Ray runs replaced: each spec's record has ``summary_of(scenario, spec)`` (None: it failed)."""
    monkeypatch.setattr(tool, "import_ray", lambda: None)

    def run_tool_specs(specs, *, scenario, **_):
        return [record(spec.seed, summary_of(Path(scenario).stem, spec), dict(spec.variant)) for spec in specs]

    monkeypatch.setattr(tool, "run_tool_specs", run_tool_specs)


@MODES
def test_exp_layers_exits_1_on_a_missed_check_and_on_a_failed_run(monkeypatch, capsys, tmp_path, json_mode):
    tool = load_tool("exp_layers")
    bad: dict[str, dict | None] = {}  # scenario stem -> the summary of its seed 1 (None: the run failed)
    fake_runs(monkeypatch, tool, lambda stem, spec: bad[stem] if spec.seed == 1 and stem in bad else layers_summary())
    argv = ["--seeds", "2", "--out", str(tmp_path)]
    code, out = run(tool, argv, json_mode, capsys)
    checks = verdicts_in(out, json_mode, "acceptance")
    assert code == 0 and len(checks) == 5 and all(v is True for v in checks.values())
    if not json_mode:  # the fill against the bound, the gripper's and the greedy packer's, per run and per layer
        assert "against the bound 38/40 (0.95), the gripper's bound 38/40 (0.95), the greedy packer 38/40" in out
        assert "layer 1: bound 18/20 (0.90), gripper 18/20 (0.90), greedy 18/20 (0.90), placements 18/18" in out
    fill = "two layers of cartons: fill_vs_greedy >= 0.95 in every run"
    bad["two_layers"] = layers_summary(fill_vs_greedy=0.8)
    code, out = run(tool, argv, json_mode, capsys)
    assert code == 1 and verdicts_in(out, json_mode, "acceptance")[fill] is False
    # One run's placements: 36 of 38 succeeded (< 95 %), both on layer 1; every other check passes.
    success = "placement success >= 95 % in every run"
    per_layer = "every layer's placements >= 95 % successful in every run"
    short = layers_summary(placement_success=36)
    short["layers"] = [short["layers"][0], {**short["layers"][1], "placement_success": 16}]
    bad["stacked_cylinders"] = short
    bad.pop("two_layers")
    code, out = run(tool, argv, json_mode, capsys)
    checks = verdicts_in(out, json_mode, "acceptance")
    assert code == 1 and checks[success] is False and checks[per_layer] is False
    assert sum(v is True for v in checks.values()) == 3
    # 37 of 38 overall passes (97 %), but all of the miss on a layer of 18: 17/18 = 94 % fails that layer.
    one_off = layers_summary(placement_success=37)
    one_off["layers"] = [one_off["layers"][0], {**one_off["layers"][1], "placement_success": 17}]
    bad["stacked_cylinders"] = one_off
    code, out = run(tool, argv, json_mode, capsys)
    checks = verdicts_in(out, json_mode, "acceptance")
    assert code == 1 and checks[success] is True and checks[per_layer] is False
    # A run without per-layer figures: that check is not measured.
    bad["stacked_cylinders"] = layers_summary(layers=None)
    code, out = run(tool, argv, json_mode, capsys)
    checks = verdicts_in(out, json_mode, "acceptance")
    assert code == 1 and checks[per_layer] is None and sum(v is True for v in checks.values()) == 4
    bad.clear()
    bad["two_layers"] = None
    code, out = run(tool, argv, json_mode, capsys)
    checks = verdicts_in(out, json_mode, "acceptance")
    assert code == 1 and checks[fill] is None and checks[success] is None
    assert checks["stacked cylinders: >= 90 % of two full layers in every run"] is True


def test_exp_layers_reads_a_record_from_before_the_greedy_packer_was_renamed(monkeypatch, capsys, tmp_path):
    """A resumed folder's older record (``ideal_items``, ``fill_vs_ideal``, no bound) is judged under the new
    names; the bound it lacks is printed n/a."""
    tool = load_tool("exp_layers")
    old = {k: v for k, v in layers_summary().items() if "bound" not in k and k not in ("greedy_items",
                                                                                       "fill_vs_greedy")}
    old.update(ideal_items=40, fill_vs_ideal=0.95,
               layers=[{"layer": x["layer"], "placements": x["placements"],
                        "placement_success": x["placement_success"], "items_in_box": x["items_in_box"],
                        "ideal_items": x["greedy_items"], "fill_vs_ideal": x["fill_vs_greedy"]}
                       for x in old["layers"]])
    fake_runs(monkeypatch, tool, lambda stem, spec: old)
    code = tool.main(["--seeds", "1", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "against the bound n/a, the gripper's bound n/a, the greedy packer 38/40 (0.95)" in out
    assert "layer 1: bound n/a, gripper n/a, greedy 18/20 (0.90), placements 18/18" in out


def mixed_summary(**changes) -> dict:
    summary = {"items_in_box": 18, "items_upright": 18, "items_placed_robot": 18, "stream_items_in_box": 18,
               "bound_items": 20, "fill_vs_bound": 0.9, "gripper_bound_items": 19, "fill_vs_gripper_bound": 18 / 19,
               "greedy_items": 18, "fill_vs_greedy": 1.0, "placements": 18, "placement_success": 18,
               "torque_within_limits": True, "carton_max_position_error_m": 0.002, "carton_max_goal_error_m": 0.006,
               "carton_max_yaw_error_deg": 1.0, "end_reason": "box full", "failures": {}, "slides_bounded": 0,
               "wall_time_s": 100.0}
    return {**summary, **changes}


@MODES
def test_exp_mixed_exits_1_on_a_missed_check_and_on_a_failed_run(monkeypatch, capsys, tmp_path, json_mode):
    tool = load_tool("exp_mixed")
    bad: dict[str, dict | None] = {}  # scenario stem -> the summary of its seed 0 (None: the run failed)
    fake_runs(monkeypatch, tool, lambda stem, spec: bad[stem] if spec.seed == 0 and stem in bad else mixed_summary())
    argv = ["--seeds", "1", "--out", str(tmp_path)]
    code, out = run(tool, argv, json_mode, capsys)
    checks = verdicts_in(out, json_mode, "acceptance")
    # 6 mm from the goal subgrid's centre, 2 mm from the plan: the 5 mm check is the plan's.
    assert code == 0 and len(checks) == 6 and all(v is True for v in checks.values())
    if not json_mode:
        assert "against the bound 18/20 (0.90), the gripper's bound 18/19 (0.95), the greedy packer 18/18" in out
        assert "cartons within 2.0 mm (goal 6.0 mm), 1.00 deg of their plan" in out
    plan = "cartons within 5 mm and 3 deg of their planned pose"
    bad["cartons"] = mixed_summary(carton_max_yaw_error_deg=4.0)
    code, out = run(tool, argv, json_mode, capsys)
    assert code == 1 and verdicts_in(out, json_mode, "acceptance")[plan] is False
    bad["cartons"] = mixed_summary(carton_max_position_error_m=0.006, carton_max_goal_error_m=0.002)
    code, out = run(tool, argv, json_mode, capsys)
    assert code == 1 and verdicts_in(out, json_mode, "acceptance")[plan] is False
    bad["cartons"] = mixed_summary(placement_success=10)  # the 3 cartons' runs: 84 / 108 < 95 %
    code, out = run(tool, argv, json_mode, capsys)
    checks = verdicts_in(out, json_mode, "acceptance")
    assert code == 1 and checks["placement success >= 95 %"] is False and sum(v is True for v in checks.values()) == 5
    bad.clear()
    bad["autonomous"] = None  # the 5 cm cylinders' run failed
    code, out = run(tool, argv, json_mode, capsys)
    checks = verdicts_in(out, json_mode, "acceptance")
    assert code == 1 and checks["5 cm cylinders fill what the greedy reference packer fills"] is None
    assert sum(v is True for v in checks.values()) == 5
    bad.clear()
    bad["mixed"] = None
    code, out = run(tool, argv, json_mode, capsys)
    checks = verdicts_in(out, json_mode, "acceptance")
    assert code == 1 and checks["fill_vs_greedy >= 0.95 in every run"] is None
    assert checks["placement success >= 95 %"] is None


def safety_summary(**changes) -> dict:
    safety = {"peak_quasi_static_n": {"hand": 80.0, "forearm": 0.0}, "peak_transient_n": {"hand": 150.0,
              "forearm": 0.0}, "unanswered_contacts": 0, "longest_contact_s": 3.0,
              "max_stop_after_human_left_s": 1.2, "timed_out_stops": 0, "items_lost": 0,
              "max_reflex_latency_s": 0.004, "contacts": 2, "crossed": 1, "reflexes": 1}
    return {"items_in_box": 20, "items_placed_robot": 20, "capacity": 20, "torque_within_limits": True,
            "placement_success": 20, "placements": 20, "failures": {}, "safety": {**safety, **changes}}


def safety_checks(out: str, json_mode: bool) -> dict:
    """exp_safety's verdicts, each named ``scenario: check`` (its JSON holds each scenario's own)."""
    if not json_mode:
        return verdicts_in(out, json_mode)
    return {f"{name}: {k}": v for name, r in json.loads(out).items() for k, v in r["acceptance"].items()}


@MODES
def test_exp_safety_exits_1_on_a_missed_check_and_on_a_failed_run(monkeypatch, capsys, tmp_path, json_mode):
    tool = load_tool("exp_safety")
    bad: dict[int, dict | None] = {}  # seed -> its summary (None: the run failed), in every scenario
    fake_runs(monkeypatch, tool, lambda stem, spec: bad.get(spec.seed, safety_summary()))
    argv = ["--seeds", "2", "--out", str(tmp_path)]
    code, out = run(tool, argv, json_mode, capsys)
    checks = safety_checks(out, json_mode)
    assert code == 0 and len(checks) > 0 and all(v is True for v in checks.values())
    bad[1] = safety_summary(longest_contact_s=7.0)
    code, out = run(tool, argv, json_mode, capsys)
    checks = safety_checks(out, json_mode)
    missed = [k for k, v in checks.items() if v is False]
    assert code == 1 and missed and all(k.endswith("no contact over 5 s") for k in missed)
    bad[1] = None
    code, out = run(tool, argv, json_mode, capsys)
    checks = safety_checks(out, json_mode)
    assert code == 1 and all(v is None for v in checks.values())


# ----- tools/exp_packing.py -----

@MODES
def test_exp_packing_exits_1_when_the_papers_scan_misses_a_capacity_or_a_box_is_missing(monkeypatch, capsys,
                                                                                       json_mode):
    tool = load_tool("exp_packing")
    short, missing = set(), set()  # boxes (index in BOXES) whose paper row packs one item short / is missing

    def measure():
        return [{"box_m": [length, width], "item_m": item, "policy": policy,
                 "items": 20 - (k in short and policy == tool.PAPER), "capacity": 20, "compactness": 0.7,
                 "scattered3_items_mean": 13.0, "scattered3_compactness_mean": 0.5}
                for k, (length, width, item) in enumerate(tool.BOXES) if k not in missing for policy in tool.POLICIES]

    monkeypatch.setattr(tool, "measure", measure)
    code, out = run(tool, [], json_mode, capsys)
    checks = verdicts_in(out, json_mode)
    assert code == 0 and len(checks) == len(tool.BOXES) and all(v is True for v in checks.values())
    short.add(2)
    code, out = run(tool, [], json_mode, capsys)
    assert code == 1 and list(verdicts_in(out, json_mode).values()) == [True, True, False, True]
    short.clear()
    missing.add(0)
    code, out = run(tool, [], json_mode, capsys)
    assert code == 1 and list(verdicts_in(out, json_mode).values()) == [None, True, True, True]
