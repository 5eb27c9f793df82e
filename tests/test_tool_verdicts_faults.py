"""The verdicts of tools/exp_faults.py (``docs/faults.md``, "The matrix"): each acceptance check passes on good
figures and fails on a missed one or a failed run (its Ray runs replaced by canned summaries)."""

from __future__ import annotations

import copy

from conftest import load_tool
from test_tool_verdicts import MODES, run, verdicts_in

from cobot_fill.experiments.runs import RunRecord

SLIP_FILL = "slips at 10 %: fill >= 0.95 of the bound"
SLIP_AGAIN = "slips at 10 %: every one on the bench or in the box (with room for the fingers) picked up again"
FRAMES_FILL = "20 % dropped frames and holes: fill within 2 % of clean"
FRAMES_SUCCESS = "20 % dropped frames and holes: placement success within 2 % of clean"
SEEN = "every fault type seen and recovered at least once"
TRACEBACK = "no run ends in a traceback"
LEDGER = "the ledger accounts for every item in every run"


def faults_summary(tool) -> dict:
    """A run with every fault injected, seen and got over, every item accounted for, and fill 0.96."""
    return {"fill_vs_bound": 0.96, "placement_success_ratio": 0.99, "end_reason": "no more items",
            "items_unaccounted": 0, "item_places": {"in the box at its goal": 19, "on the bench": 1},
            "failures": {"grasp failed": 1, tool.NO_ROOM[0]: 1},
            "faults": {"injected": {kind: 1 for kind in tool.KIND.values()},
                       "frames_rejected": {"stale frame": 2, "frozen frame": 1}, "marker_waits_s": [1.0],
                       "frames_waited_s": 0.5, "dropped_recovery_s": [7.0], "slips": 3,
                       "slips_landed": {"bench": 1, "box": 2}, "slips_picked_again": 2}}


@MODES
def test_exp_faults_exits_1_on_each_missed_check_and_on_a_failed_run(monkeypatch, capsys, tmp_path, json_mode):
    tool = load_tool("exp_faults")
    names = {tuple(sorted(keys.items())): name for name, keys in tool.variants().items()}
    bad: dict[str, dict | None] = {}  # variant -> the summary of its seed 1 (None: the run failed)

    blind: set[str] = set()  # variants whose every run shows no grasp tried again

    def summary_of(_stem, spec):
        name = names[tuple(sorted(dict(spec.variant).items()))]
        summary = copy.deepcopy(bad[name]) if spec.seed == 1 and name in bad else faults_summary(tool)
        if name in blind:
            summary["failures"] = {}
        return summary

    def run_tool_specs(specs, **_):  # the clean runs' variant is {}
        return [RunRecord(run_id=spec.run_id, variant=dict(spec.variant), seed=spec.seed, overrides=[],
                          ok=(summary := summary_of(None, spec)) is not None, wall_s=1.0, summary=summary,
                          error=None if summary is not None else "RuntimeError: boom") for spec in specs]

    monkeypatch.setattr(tool, "import_ray", lambda: None)
    monkeypatch.setattr(tool, "run_tool_specs", run_tool_specs)
    argv = ["--seeds", "2", "--out", str(tmp_path)]

    def checks_with(**changes) -> tuple[int, dict]:
        bad.clear()
        bad.update(changes)
        code, out = run(tool, argv, json_mode, capsys)
        return code, verdicts_in(out, json_mode, "acceptance")

    code, checks = checks_with()
    assert code == 0 and len(checks) == 7 and all(v is True for v in checks.values())
    lower = faults_summary(tool) | {"fill_vs_bound": 0.90}
    code, checks = checks_with(slip_10=lower)  # (slip_high is the same runs): (0.96 + 0.90) / 2 < 0.95
    assert code == 1 and checks[SLIP_FILL] is False and sum(v is False for v in checks.values()) == 1
    left = faults_summary(tool)
    left["faults"]["slips_picked_again"] = 1  # 1 on the bench and 1 in the box with room: 2 to pick again
    code, checks = checks_with(slip_10=left)
    assert code == 1 and checks[SLIP_AGAIN] is False and sum(v is False for v in checks.values()) == 1
    code, checks = checks_with(frames_20=faults_summary(tool) | {"fill_vs_bound": 0.90})  # mean 0.93 < 0.96 - 0.02
    assert code == 1 and checks[FRAMES_FILL] is False and checks[FRAMES_SUCCESS] is True
    code, checks = checks_with(frames_20=faults_summary(tool) | {"placement_success_ratio": 0.90})
    assert code == 1 and checks[FRAMES_SUCCESS] is False and checks[FRAMES_FILL] is True
    lost = faults_summary(tool) | {"items_unaccounted": 1}
    code, checks = checks_with(knocked_low=lost)
    assert code == 1 and checks[LEDGER] is False and checks[SEEN] is True
    blind.update({"fingers_not_closing_low", "fingers_not_closing_high"})
    code, checks = checks_with()
    assert code == 0 and checks[SEEN] is True  # seen in the runs with every fault: "at least once"
    blind.add("all")
    code, checks = checks_with()
    assert code == 1 and checks[SEEN] is False and sum(v is False for v in checks.values()) == 1
    blind.clear()
    code, checks = checks_with(clean=None)
    assert code == 1 and checks[TRACEBACK] is False and checks[LEDGER] is False
