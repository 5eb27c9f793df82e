"""A report carries what made it (versions, platform, commit, the config's hash), and ``cobot-fill replay``
re-runs it from its own config and seed: ``identical``, or the first key that differs with both values."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

import cobot_fill
from cobot_fill.cli import main
from cobot_fill.experiments.replay import NOT_COMPARED, config_edited, environment_changes, first_difference
from cobot_fill.paths import scenes_dir
from cobot_fill.provenance import BUILD_INFO, MAIN_DEPENDENCIES, config_sha256, git_state

AUTONOMOUS = str(scenes_dir() / "autonomous.toml")
#: One item, and a short wait for the next at the end (the scenario waits 20 s for an item that never comes).
ONE_ITEM = ["--set", "scene.items.count=1", "--set", "task.item_wait_s=3"]


@pytest.fixture(scope="module")
def one_item_report(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "r.json"
    assert main(["run", AUTONOMOUS, *ONE_ITEM, "--report", str(path), "--quiet"]) == 0
    return path


@pytest.fixture(scope="module")
def replayed(one_item_report):
    """(exit code, what it printed, the replay's report) of ``cobot-fill replay`` on the one-item report."""
    import contextlib
    import io

    again = one_item_report.parent / "again.json"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["replay", str(one_item_report), "--report", str(again), "--quiet"])
    return code, out.getvalue(), json.loads(again.read_text())


def test_the_report_says_what_made_it(one_item_report):
    report = json.loads(one_item_report.read_text())
    made = report["provenance"]
    assert made["project_version"] == cobot_fill.__version__ and made["max_sim_s"] == 3600.0
    assert set(made["versions"]) == set(MAIN_DEPENDENCIES) and all(made["versions"].values())
    assert made["python"].startswith("CPython 3.") and made["platform"]
    assert made["config_sha256"] == config_sha256(report["config"])
    assert report["config"]["scene"]["items"]["count"] == 1  # the resolved config, overrides applied
    root = Path(cobot_fill.__file__).resolve().parents[1]
    if (root / ".git").exists():  # the suite runs on the checkout: its commit
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True)
        assert made["git_commit"] == head.stdout.strip() and isinstance(made["git_dirty"], bool)


def test_an_installed_copy_names_the_commit_its_wheel_was_built_from(tmp_path):
    """Outside a checkout the commit comes from what the wheel's build wrote (tools/hatch_build.py)."""
    package = tmp_path / "site-packages" / "cobot_fill"
    package.mkdir(parents=True)
    assert git_state(package) == (None, None)  # no checkout, no build info: not known
    (package / BUILD_INFO).write_text(json.dumps({"git_commit": "ab" * 20, "git_dirty": False}))
    assert git_state(package) == ("ab" * 20, False)
    (package / BUILD_INFO).write_text("not json")
    assert git_state(package) == (None, None)


def test_a_replay_is_identical_and_a_changed_gain_names_the_first_key_that_differs(one_item_report, replayed,
                                                                                    capsys):
    code, printed, again = replayed
    assert code == 0 and printed.strip().splitlines()[-1] == "identical"
    assert first_difference(json.loads(one_item_report.read_text()), again) is None
    assert main(["replay", str(one_item_report), "--set", "controller.k_low_n_per_m=201", "--quiet"]) == 1
    line = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("differs: "))
    key = line.removeprefix("differs: ").split(":")[0]
    assert key and not key.startswith(tuple(NOT_COMPARED)) and "in the report" in line and "replayed" in line
    assert not key.startswith("config."), key  # the run changed, before the config key that changed it


def test_a_tampered_report_differs_from_its_replay_at_the_tampered_key(one_item_report, replayed):
    report = json.loads(one_item_report.read_text())
    report["placements"][0]["tilt_deg"] += 1e-9
    report["wall_time_s"] = 1e6  # the machine's figures are not compared
    difference = first_difference(report, replayed[2])
    assert difference.key == "placements.0.tilt_deg" and difference.old == difference.new + 1e-9


def test_a_report_whose_config_was_edited_is_told_apart(one_item_report):
    report = json.loads(one_item_report.read_text())
    assert not config_edited(report)
    report["config"]["controller"]["k_low_n_per_m"] += 1.0
    assert config_edited(report)


def test_a_replay_with_a_bad_value_or_of_a_file_that_is_no_report_fails_before_running(one_item_report, tmp_path,
                                                                                         capsys):
    assert main(["replay", str(one_item_report), "--set", "controller.k_low_n_per_m=-1"]) == 2
    assert "controller.k_low_n_per_m" in capsys.readouterr().err
    other = tmp_path / "x.json"
    other.write_text('{"items": 3}')
    assert main(["replay", str(other)]) == 2
    assert "not a run report" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "missing.json")]) == 2
    assert "not found" in capsys.readouterr().err


def test_the_first_difference_follows_the_reports_order_and_leaves_out_the_machine():
    old = {"scenario": "a", "placements": [{"x": 1.0, "ok": True}, {"x": 2.0, "ok": True}], "wall_time_s": 3.0,
           "provenance": {"git_commit": "abc"}, "config": {"seed": 0}}
    assert first_difference(old, json.loads(json.dumps(old))) is None
    new = json.loads(json.dumps(old)) | {"wall_time_s": 9.0, "provenance": {"git_commit": "def"}}
    assert first_difference(old, new) is None
    new["placements"][1]["x"] = 2.5
    new["config"]["seed"] = 1
    difference = first_difference(old, new)
    assert (difference.key, difference.old, difference.new) == ("placements.1.x", 2.0, 2.5)
    new = json.loads(json.dumps(old))
    new["placements"][0]["ok"] = 1  # 1 is not True
    assert first_difference(old, new).key == "placements.0.ok"
    new = json.loads(json.dumps(old))
    new["placements"].append({"x": 3.0, "ok": False})  # an item the old report lacks: shown whole
    difference = first_difference(old, new)
    assert (difference.key, difference.old, difference.new) == ("placements.2", None, {"x": 3.0, "ok": False})
    # Keys are paths, not dotted strings: a key with a dot in it does not stand for a nested one.
    assert first_difference({"a": {"b.c": 1}}, {"a": {"b": {"c": 1}}}).key == "a.b.c"
    assert (first_difference({"a": []}, {"a": [5]}).key, first_difference({"a": []}, {"a": [5]}).new) == ("a.0", 5)
    assert environment_changes({"versions": {"mujoco": "4.1.0"}}, {"versions": {"mujoco": "4.2.0"}}) == [
        "mujoco 4.1.0 -> 4.2.0"]
