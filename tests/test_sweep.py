"""``cobot-fill sweep`` and ``cobot-fill tune``: what runs, resuming, a killed writer, the summaries.

The runs are real scenario runs (one item each, so that they take seconds) on a local Ray with one or two
workers; the arithmetic of ids, seeds and stores is checked without Ray.
"""

from __future__ import annotations

import csv
import json
import sys
import tomllib

import pytest

from cobot_fill.cli import main
from cobot_fill.config import load_scenario
from cobot_fill.experiments.sweep import (
    ResultStore,
    RunRecord,
    SweepError,
    parse_seeds,
    parse_vary,
    plan_runs,
    run_scenario_summary,
    run_specs,
    summarize,
)
from cobot_fill.experiments.tune import overlay_toml, parse_param, score
from cobot_fill.paths import scenes_dir

AUTONOMOUS = str(scenes_dir() / "autonomous.toml")
ONE_ITEM = ["scene.items.count=1", "task.max_items=1"]


def test_seeds_and_values_parse_and_bad_ones_say_why():
    assert list(parse_seeds("0:4")) == [0, 1, 2, 3] and list(parse_seeds("3")) == [0, 1, 2]
    assert parse_vary("controller.k_low_n_per_m=150,300") == ("controller.k_low_n_per_m", ["150", "300"])
    assert parse_vary("robot.initial_q_rad=[0,1],[2,3]")[1] == ["[0,1]", "[2,3]"]
    for bad in ("4:2", "a:b", "-1:3"):
        with pytest.raises(SweepError, match="--seeds"):
            parse_seeds(bad)
    for bad in ("controller.k_low_n_per_m", "=1,2", "k=1,,2", "k=1,1"):
        with pytest.raises(SweepError, match="--vary"):
            parse_vary(bad)
    assert parse_param("controller.k_low_n_per_m=100:400:log").log
    for bad in ("k=1", "k=2:1", "k=0:1:log", "k=a:b", "k=1:2:lin"):
        with pytest.raises(SweepError, match="--param"):
            parse_param(bad)


def test_runs_are_the_product_seed_by_seed_with_stable_distinct_ids():
    specs = plan_runs([("a", ["1", "2"]), ("b", ["x", "y", "z"])], range(2))
    assert len(specs) == 12 and len({s.run_id for s in specs}) == 12
    assert [s.seed for s in specs[:6]] == [0] * 6  # every variant at seed 0 first
    again = plan_runs([("a", ["1", "2"]), ("b", ["x", "y", "z"])], range(2))
    assert [s.run_id for s in specs] == [s.run_id for s in again]
    assert specs[0].overrides(["c=3"]) == ["c=3", "a=1", "b=x", "seed=0"]
    with pytest.raises(SweepError, match="twice"):
        plan_runs([("a", ["1"]), ("a", ["2"])], range(1))


def _record(run_id: str, ok: bool = True) -> RunRecord:
    return RunRecord(run_id=run_id, variant={"a": "1"}, seed=0, overrides=["a=1", "seed=0"], ok=ok,
                     error=None if ok else "RuntimeError: x", wall_s=1.0,
                     summary={"placements": 2, "placement_success": 1, "fill_ratio": 0.5,
                              "placement_failures": {"jam": 1}, "failures": {}} if ok else None)


def test_the_store_drops_a_partial_line_and_never_writes_one(tmp_path):
    path = tmp_path / "runs.jsonl"
    store = ResultStore(path)
    store.add(_record("a"))
    store.add(_record("b"))
    assert not (tmp_path / "runs.jsonl.tmp").exists()
    whole = path.read_text()
    path.write_text(whole + whole.splitlines()[0][:40])  # what a writer killed mid-line would leave
    reread = ResultStore(path)
    assert set(reread.records) == {"a", "b"} and reread.dropped == 1
    assert path.read_text() == whole  # repaired on reading
    # A check of the check: a complete file is read whole, nothing dropped.
    assert ResultStore(path).dropped == 0


def test_summaries_pool_placements_and_count_failed_runs():
    rows = summarize([_record("a"), _record("b"), _record("c", ok=False)])
    (row,) = rows
    assert (row["runs"], row["failed_runs"], row["placements"]) == (3, 1, 4)
    assert row["placement_success_pooled"] == 0.5 and row["placement_failures"] == "jam x2"
    assert row["errors"] == "RuntimeError: x x1"


def test_objective_ranks_success_first_then_force():
    good = [{"placements": 4, "placement_success": 4, "peak_place_force_n": 30.0, "cycle_time_mean_s": 40.0}]
    gentle = [{"placements": 4, "placement_success": 3, "peak_place_force_n": 5.0, "cycle_time_mean_s": 20.0}]
    assert score(good, "default") > score(gentle, "default")
    assert score(gentle, "force") > score(good, "force")
    soft = [{**good[0], "peak_place_force_n": 10.0}]
    assert score(soft, "default") > score(good, "default")
    text = overlay_toml({"controller.k_low_n_per_m": 210.5, "planning.slide_threshold_n": 9.0}, ["best"])
    assert tomllib.loads(text) == {"controller": {"k_low_n_per_m": 210.5}, "planning": {"slide_threshold_n": 9.0}}


def test_without_ray_the_sweep_says_how_to_install_it(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "ray", None)
    code = main(["sweep", AUTONOMOUS, "--out", str(tmp_path / "d"), "--set", "scene.items.count=1"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "Ray is not installed" in err and 'pip install ".[sweep]"' in err


def test_a_bad_varied_value_fails_before_anything_runs(capsys, tmp_path):
    code = main(["sweep", AUTONOMOUS, "--out", str(tmp_path / "d"), "--vary", "controller.k_low_n_per_m=150,-3"])
    err = capsys.readouterr().err
    assert code == 2 and "controller.k_low_n_per_m=-3" in err and "greater than 0" in err
    assert not (tmp_path / "d" / "runs.jsonl").exists()


@pytest.fixture(scope="module")
def ray_local():
    import ray
    yield ray
    ray.shutdown()


def _lines(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.mark.slow
def test_sweep_runs_resumes_and_finishes_what_a_killed_sweep_left(ray_local, tmp_path, capsys):
    out = tmp_path / "d"
    argv = ["sweep", AUTONOMOUS, "--seeds", "0:1", "--vary", "controller.k_low_n_per_m=150,300",
            *[a for kv in ONE_ITEM for a in ("--set", kv)], "--workers", "1", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    lines = _lines(out / "runs.jsonl")
    assert len(lines) == 2 and all(line["ok"] for line in lines)
    assert {(line["variant"]["controller.k_low_n_per_m"], line["seed"]) for line in lines} == {("150", 0), ("300", 0)}
    assert all(line["summary"]["placements"] == 1 for line in lines)
    with (out / "summary.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["controller.k_low_n_per_m"] for r in rows] == ["150", "300"] and all(r["runs"] == "1" for r in rows)
    assert (out / "summary.png").stat().st_size > 0
    before = (out / "runs.jsonl").read_text()

    assert main(argv) == 0  # again: nothing new
    assert (out / "runs.jsonl").read_text() == before

    # Killed mid-write: one whole line and part of the second, and the writer's temporary file.
    kept = before.splitlines()
    (out / "runs.jsonl").write_text(kept[0] + "\n" + kept[1][:57])
    (out / "runs.jsonl.tmp").write_text(kept[1][:20])
    assert main(argv) == 0
    after = _lines(out / "runs.jsonl")
    assert len(after) == 2 and len({line["run_id"] for line in after}) == 2
    assert {line["run_id"] for line in after} == {json.loads(line)["run_id"] for line in kept}
    assert not (out / "runs.jsonl.tmp").exists()
    # The runs done again gave the same figures (same scenario, same seed).
    first = {json.loads(line)["run_id"]: json.loads(line)["summary"] for line in kept}
    for line in after:
        assert line["summary"]["placement_success"] == first[line["run_id"]]["placement_success"]

    # Another sweep in the same folder is refused, naming what differs.
    assert main([*argv, "--set", "controller.damping_ratio=0.9"]) == 2
    assert "holds another sweep (set differ)" in capsys.readouterr().err


def test_a_failing_run_is_recorded_and_the_sweep_goes_on(ray_local, tmp_path):
    # run_specs is what sweep() calls after validating: here a value only the worker finds wrong.
    store = ResultStore(tmp_path / "runs.jsonl")
    specs = plan_runs([("controller.k_low_n_per_m", ["-3", "200"])], range(1))
    records = run_specs(specs, store, fn=run_scenario_summary, args=(AUTONOMOUS, 600.0), base_overrides=ONE_ITEM,
                        workers=2, quiet=True)
    bad, good = records
    assert not bad.ok and bad.summary is None
    assert "ConfigError" in bad.error and "controller.k_low_n_per_m" in bad.error
    assert good.ok and good.summary["placements"] == 1
    assert set(ResultStore(tmp_path / "runs.jsonl").records) == {bad.run_id, good.run_id}


@pytest.mark.slow
def test_tune_resumes_after_a_kill_and_writes_the_best_overlay(ray_local, tmp_path):
    import optuna

    out = tmp_path / "t"
    argv = ["tune", AUTONOMOUS, "--param", "controller.k_low_n_per_m=100:400:log",
            "--param", "planning.slide_threshold_n=8:12", "--trials", "2", "--seeds", "0:1",
            *[a for kv in ONE_ITEM for a in ("--set", kv)], "--workers", "1", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    study = optuna.load_study(study_name="cobot-fill", storage=f"sqlite:///{out / 'study.db'}")
    assert len(study.trials) == 2
    # Killed mid-trial: a trial left running in the study. Resumed, it is failed and its values asked again.
    stale = study.ask({"controller.k_low_n_per_m": optuna.distributions.FloatDistribution(100, 400, log=True),
                       "planning.slide_threshold_n": optuna.distributions.FloatDistribution(8, 12)})
    assert main([*argv[:7], "3", *argv[8:]]) == 0
    study = optuna.load_study(study_name="cobot-fill", storage=f"sqlite:///{out / 'study.db'}")
    states = [t.state.name for t in study.trials]
    assert states.count("COMPLETE") == 3 and states[stale.number] == "FAIL"
    assert study.trials[-1].params == stale.params
    assert len(_lines(out / "runs.jsonl")) == 3
    best = tomllib.loads((out / "best.toml").read_text())
    assert best["controller"]["k_low_n_per_m"] == pytest.approx(study.best_params["controller.k_low_n_per_m"])
    overlaid = tmp_path / "tuned.toml"
    overlaid.write_text(f'include = ["{AUTONOMOUS}", "{out / "best.toml"}"]\n')
    assert load_scenario(overlaid).planning.slide_threshold_n == pytest.approx(
        study.best_params["planning.slide_threshold_n"])
    assert (out / "trials.png").stat().st_size > 0


def test_ray_and_optuna_load_only_when_a_sweep_starts():
    import subprocess

    code = ("import sys, cobot_fill.cli, cobot_fill.experiments.sweep, cobot_fill.experiments.tune; "
            "print(sorted(m for m in ('ray', 'optuna') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_a_run_whose_worker_died_runs_again_and_a_failed_one_only_when_asked():
    from cobot_fill.experiments.sweep import _again

    died = _record("a", ok=False).model_copy(update={"error": "worker failed: NodeDiedError: node went away"})
    failed = _record("b", ok=False)
    assert _again(died, retry_failed=False) and _again(died, retry_failed=True)
    assert not _again(failed, retry_failed=False) and _again(failed, retry_failed=True)
    assert not _again(_record("c"), retry_failed=True)
