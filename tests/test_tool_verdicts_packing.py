"""The verdicts of tools/bench_packing.py and tools/exp_fill.py: each check passes on good figures, fails
on a missed one and is NOT MEASURED without the runs it needs (their packing and Ray runs replaced)."""

from __future__ import annotations

from conftest import load_tool
from test_tool_verdicts import MODES, fake_runs, run, verdicts_in

SCORED = "scored >= 65% space utilisation in setting 1"


@MODES
def test_bench_packing_exits_1_below_65_percent_and_without_the_scored_rule(monkeypatch, capsys, json_mode):
    tool = load_tool("bench_packing")
    utilisation = {"paper": 0.62, "scored": 0.68}
    monkeypatch.setattr(tool, "pack_range", lambda rule, lookahead, seeds: [
        (utilisation[rule] + 0.01 * lookahead + 0.001 * (s % 3), 25, 0.1) for s in seeds])
    code, out = run(tool, ["--sequences", "20", "--lookahead-sequences", "5"], json_mode, capsys)
    assert code == 0 and verdicts_in(out, json_mode, "checks") == {SCORED: True}
    if not json_mode:
        assert "68.1%" in out and "(published)" in out and "76.0%" in out and "60.5%" in out
    utilisation["scored"] = 0.64
    code, out = run(tool, ["--sequences", "20", "--lookahead-sequences", "5"], json_mode, capsys)
    assert code == 1 and verdicts_in(out, json_mode, "checks") == {SCORED: False}
    code, out = run(tool, ["--sequences", "0", "--lookahead-sequences", "5"], json_mode, capsys)
    assert code == 1 and verdicts_in(out, json_mode, "checks") == {SCORED: None}


def fill_summary(**changes) -> dict:
    summary = {"items_in_box": 20, "items_placed_robot": 20, "stream_items_in_box": 20, "bound_items": 20,
               "bound_upper": 20, "fill_vs_bound": 1.0, "gripper_bound_items": 20, "fill_vs_gripper_bound": 1.0,
               "placements": 20, "placement_success": 20, "cycle_time_mean_s": 20.0, "end_reason": "box full",
               "failures": {}, "wall_time_s": 30.0}
    return {**summary, **changes}


@MODES
def test_exp_fill_exits_1_on_a_missed_check_and_on_a_failed_run(monkeypatch, capsys, tmp_path, json_mode):
    tool = load_tool("exp_fill")
    bad: dict[tuple[str, str], dict | None] = {}  # (scenario stem, box width) -> the summary of seed 0

    def summary_of(stem: str, spec) -> dict | None:
        width = dict(spec.variant)["scene.box.inner_width_m"]
        return bad[(stem, width)] if spec.seed == 0 and (stem, width) in bad else fill_summary()

    fake_runs(monkeypatch, tool, summary_of)
    argv = ["--seeds", "2", "--out", str(tmp_path)]
    code, out = run(tool, argv, json_mode, capsys)
    checks = verdicts_in(out, json_mode, "acceptance")
    assert code == 0 and len(checks) == 5 and all(v is True for v in checks.values())
    if not json_mode:
        assert "cartons scored 2 layer(s) 0.305 x 0.245 seed 1: bound 20/20 (1.00)" in out
    bad[("cartons", "0.245")] = fill_summary(stream_items_in_box=17, fill_vs_bound=0.85)
    checks = verdicts_in(run(tool, argv, json_mode, capsys)[1], json_mode, "acceptance")
    assert checks["cartons: fill_vs_bound >= 0.90 in every run"] is False
    assert checks["mixed: fill_vs_bound >= 0.85 in every run"] is True
    bad.clear()
    bad[("autonomous", "0.22")] = fill_summary(stream_items_in_box=15, bound_items=18, fill_vs_bound=15 / 18)
    bad[("autonomous", "0.245")] = fill_summary(placement_success=19)
    code, out = run(tool, argv, json_mode, capsys)
    checks = verdicts_in(out, json_mode, "acceptance")
    assert code == 1 and checks["the hexagonal box filled to the hexagonal lattice's count"] is False
    assert checks["the default box of cylinders 20/20, every placement a success"] is False
    assert checks["placement success >= 98 % pooled"] is True  # 718 of the 36 scored runs' 720
    bad.clear()
    bad[("mixed", "0.265")] = None  # a mixed run failed
    code, out = run(tool, argv, json_mode, capsys)
    checks = verdicts_in(out, json_mode, "acceptance")
    assert code == 1 and checks["mixed: fill_vs_bound >= 0.85 in every run"] is None
    assert checks["placement success >= 98 % pooled"] is None and checks["cartons: fill_vs_bound >= 0.90 in every run"]
    bad.clear()
    bad[("cartons", "0.235")] = fill_summary(placement_success=10)  # 700 of 720 (1 and 2 layers)
    checks = verdicts_in(run(tool, argv, json_mode, capsys)[1], json_mode, "acceptance")
    assert checks["placement success >= 98 % pooled"] is False
