"""The CLI explains every failure in one line on stderr, with exit code 2 (nothing simulated: arguments,
the scenario, output paths) or 3 (the run failed mid-way; its partial report still written), and never
shows a traceback."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from cobot_fill.cli import main
from cobot_fill.paths import scenes_dir

AUTONOMOUS = str(scenes_dir() / "autonomous.toml")


def write(tmp_path, name: str, text: str | bytes):
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return str(path)


HUMAN = '[human]\nenabled = true\nsupply_items = 2\n[[human.actions]]\n'

#: (id, argv builder (tmp_path -> argv), exit code, what the one line must name)
CASES = [
    ("binary file", lambda p: ["validate", write(p, "x.toml", bytes(range(256)) * 4)], 2, "not a text file"),
    ("a folder as scenario", lambda p: ["run", str(p)], 2, "is a folder"),
    ("missing file", lambda p: ["validate", str(p / "nope.toml")], 2, "not found"),
    ("bad TOML", lambda p: ["validate", write(p, "x.toml", "[controller\n")], 2, "not valid TOML"),
    ("TOML with a duplicate key", lambda p: ["run", write(p, "x.toml", "seed = 1\nseed = 2\n")], 2, "not valid TOML"),
    ("unknown key", lambda p: ["validate", write(p, "x.toml", "[controller]\nstifness = 3\n")], 2,
     "controller.stifness: unknown key"),
    ("a table that is a number", lambda p: ["validate", write(p, "x.toml", "scene = 3\n")], 2, "scene"),
    ("wrong type", lambda p: ["run", write(p, "x.toml", '[controller]\ndamping_ratio = "high"\n')], 2,
     "controller.damping_ratio"),
    ("NaN", lambda p: ["validate", write(p, "x.toml", "[controller]\ndamping_ratio = nan\n")], 2, "finite"),
    ("negative stiffness", lambda p: ["run", AUTONOMOUS, "--set", "controller.k_low_n_per_m=-1"], 2,
     "controller.k_low_n_per_m"),
    ("--set without =", lambda p: ["run", AUTONOMOUS, "--set", "controller.k_low_n_per_m"], 2, "expected key=value"),
    ("--set into a value", lambda p: ["validate", AUTONOMOUS, "--set", "seed.x=1"], 2, "not a table"),
    ("initial joints out of range", lambda p: ["validate", AUTONOMOUS, "--set", "robot.initial_q_rad=[0,0,0,0,0,0,0]"],
     2, "joint range"),
    ("unknown human action", lambda p: ["validate", write(p, "x.toml", HUMAN + 'action = "dance"\n')], 2,
     "human.actions.0.action"),
    ("box beyond reach", lambda p: ["run", AUTONOMOUS, "--set", "scene.box.center_x_m=0.75"], 2,
     "scene.box: the box's corner"),
    ("box outside the camera's view", lambda p: ["validate", AUTONOMOUS, "--set", "scene.box.center_y_m=0.45"], 2,
     "outside the camera's view"),
    ("pick station beyond reach", lambda p: ["validate", AUTONOMOUS, "--set", "scene.conveyor.pick_x_m=0.8"], 2,
     "scene.conveyor: the pick station"),
    ("marker outside the camera's view", lambda p: ["validate", AUTONOMOUS, "--set", "scene.camera.y_m=0.2"], 2,
     "ArUco marker"),
    ("grid coarser than a third of the item", lambda p: ["run", AUTONOMOUS, "--set",
                                                          "perception.grid_resolution_m=0.03"], 2,
     "perception.grid_resolution_m"),
    ("monitor above the camera's resolution", lambda p: ["validate", AUTONOMOUS, "--set", "safety.monitor=true",
                                                         "--set", "safety.monitor_resolution_px=[800,600]"], 2,
     "safety.monitor_resolution_px"),
    ("human cell outside the box", lambda p: ["run", write(
        p, "x.toml", HUMAN + 'action = "add_item"\ncell = [4, 0]\n')], 2, "human.actions[0].cell"),
    ("human move_item outside the box", lambda p: ["validate", write(
        p, "x.toml", HUMAN + 'action = "move_item"\nfrom_xy_m = [0.05, 0.05]\nto_xy_m = [0.5, 0.05]\n')], 2,
     "human.actions[0].to_xy_m"),
    ("human moves the box off the bench", lambda p: ["validate", write(
        p, "x.toml", HUMAN + 'action = "move_box"\nto_xy_m = [1.5, 0.0]\n')], 2, "would not fit on the bench"),
    ("human moves the box out of reach", lambda p: ["validate", write(
        p, "x.toml", HUMAN + 'action = "move_box"\nto_xy_m = [0.78, 0.0]\n')], 2, "out of the arm's reach"),
    ("unknown robot body", lambda p: ["run", write(
        p, "x.toml", HUMAN + 'action = "reach_to_robot"\nrobot_body = "link9"\n')], 2, "human.actions[0].robot_body"),
    ("human adds more than his supply", lambda p: ["validate", write(
        p, "x.toml", '[human]\nenabled = true\n[[human.actions]]\naction = "add_item"\n')], 2, "supply_items"),
    ("report into a missing folder", lambda p: ["run", AUTONOMOUS, "--report", str(p / "no" / "r.json")], 2,
     "does not exist"),
    ("report is a folder", lambda p: ["run", AUTONOMOUS, "--report", str(p)], 2, "--report"),
    ("recording into a missing folder", lambda p: ["run", AUTONOMOUS, "--rrd", str(p / "no" / "r.rrd")], 2, "--rrd"),
    ("negative --max-sim-s", lambda p: ["run", AUTONOMOUS, "--max-sim-s", "-5"], 2, "--max-sim-s"),
    ("NaN --max-sim-s", lambda p: ["run", AUTONOMOUS, "--max-sim-s", "nan"], 2, "--max-sim-s"),
    ("negative seed", lambda p: ["run", AUTONOMOUS, "--seed", "-1"], 2, "seed"),
    ("seed not a number", lambda p: ["run", AUTONOMOUS, "--seed", "abc"], 2, "--seed"),
    ("unknown command", lambda p: ["fill", AUTONOMOUS], 2, "invalid choice"),
    ("demo at zero speed", lambda p: ["demo", "--speed", "0"], 2, "--speed"),
]


@pytest.fixture
def no_simulation(monkeypatch):
    """Nothing may be simulated for an input refused before the run."""
    import cobot_fill.cell as cell
    import cobot_fill.demo as demo

    def must_not_run(*_args, **_kwargs):
        raise AssertionError("a simulation started despite a bad input")

    monkeypatch.setattr(cell, "World", must_not_run)
    monkeypatch.setattr(demo, "run_demo", must_not_run)


@pytest.mark.parametrize(("argv", "code", "names"), [case[1:] for case in CASES], ids=[case[0] for case in CASES])
def test_a_malformed_input_gives_one_line_and_an_exit_code(argv, code, names, tmp_path, capsys, no_simulation):
    assert len(CASES) >= 30
    assert main(argv(tmp_path)) == code
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert len(lines) == 1, captured.err
    assert names in lines[0], lines[0]
    assert "Traceback" not in captured.err + captured.out
    assert lines[0].startswith("cobot-fill")


def test_a_run_that_fails_mid_way_exits_3_with_its_partial_report(tmp_path, capsys, monkeypatch):
    """The camera dies at the first look at the box (while the gripper closes on the first item,
    ``additions.plan_during_pick``): exit 3, one line saying when and where, and the report of what was
    done is written."""
    from cobot_fill.perception import Perception

    def broken(*_args, **_kwargs):
        raise RuntimeError("the depth stream stopped")

    monkeypatch.setattr(Perception, "update_grid", broken)
    out = tmp_path / "partial.json"
    code = main(["run", AUTONOMOUS, "--set", "scene.items.count=1", "--quiet", "--report", str(out)])
    assert code == 3
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1
    assert "failed at t =" in lines[0] and "pick_from_conveyor" in lines[0] and "depth stream stopped" in lines[0]
    assert "partial report" in lines[0]
    report = json.loads(out.read_text())
    assert report["items_placed_robot"] == 0 and report["sim_time_s"] > 2.0
    assert f"t = {report['sim_time_s']:.2f} s" in lines[0]  # the report is of the moment it failed


def test_the_installed_command_shows_no_traceback(tmp_path):
    """The same through a real process: a binary scenario file."""
    path = write(tmp_path, "x.toml", b"\x00\xff\xfe" * 100)
    done = subprocess.run([sys.executable, "-m", "cobot_fill.cli", "run", path], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "not a text file" in done.stderr and "Traceback" not in done.stderr
