"""Config validation: bad values fail before a simulation starts, naming the key."""

from __future__ import annotations

import json

import pytest

from cobot_fill.cli import main
from cobot_fill.config import ConfigError, ScenarioConfig, apply_overrides, load_scenario, parse_scenario
from cobot_fill.paths import scenes_dir


def test_defaults_and_shipped_scenarios_load():
    default = parse_scenario({})
    assert default == ScenarioConfig()
    assert default.controller.k_high_n_per_m == 1400.0
    assert default.controller.k_low_n_per_m == 200.0
    files = sorted(scenes_dir().glob("*.toml"))
    assert files, "scenes/ should hold scenario files"
    for path in files:
        load_scenario(path)
    assert load_scenario(scenes_dir() / "default.toml") == default


@pytest.mark.parametrize(
    ("data", "key", "reason"),
    [
        ({"controller": {"translational_stiffness_n_per_m": [1400, -5, 1400]}},
         "controller.translational_stiffness_n_per_m.1", "greater than 0"),
        ({"controller": {"rotational_stiffness_nm_per_rad": [0, 10, 10]}},
         "controller.rotational_stiffness_nm_per_rad.0", "greater than 0"),
        ({"controller": {"k_high_n_per_m": float("nan")}}, "controller.k_high_n_per_m", "finite"),
        ({"controller": {"damping_ratio": float("inf")}}, "controller.damping_ratio", "finite"),
        ({"controller": {"damping_ratio": "high"}}, "controller.damping_ratio", "valid number"),
        ({"controller": {"stiffnes": 3}}, "controller.stiffnes", "unknown key"),
        ({"strategy": {"rule": "greedy"}}, "strategy.rule", "'paper' or 'scored'"),
        ({"scene": {"items": {"count": 2.5}}}, "scene.items.count", "integer"),
        ({"controller": {"torque_rate_limit_nm_per_s": 5000}}, "controller.torque_rate_limit_nm_per_s", "1000"),
        ({"robot": {"initial_q_rad": [0, 0, 0, 0, 0, 0, 0]}}, "robot", "joint range"),
        ({"scene": {"box": {"center_x_m": 5.0}}}, "scene", "does not fit on the bench"),
        ({"scene": {"conveyor": {"marker_dictionary": "DICT_NOPE"}}}, "scene.conveyor", "not an OpenCV ArUco"),
        ({"scene": {"items": {"kinds": [{"shape": "carton", "size_m": [0.10, 0.08, 0.05]}]}}},
         "scene.items.kinds.0", "wider than the Franka Hand grasps"),
        ({"scene": {"items": {"kinds": [{"shape": "cylinder", "diameter_m": 0.078, "height_m": 0.06}]}}},
         "scene.items.kinds.0", "wider than the Franka Hand grasps"),
        ({"scene": {"items": {"kinds": [{"shape": "carton", "size_m": [0.06, 0.10, 0.05]}]}}},
         "scene.items.kinds.0", "exceeds the length"),
        ({"scene": {"items": {"kinds": [{"shape": "carton", "diameter_m": 0.06}]}}},
         "scene.items.kinds.0", "a carton gives size_m"),
        ({"scene": {"items": {"kinds": [{"shape": "cylinder", "diameter_m": 0.06}]}}},
         "scene.items.kinds.0", "a cylinder gives diameter_m and height_m"),
        ({"scene": {"items": {"diameter_m": 0.05, "kinds": [{"shape": "cylinder", "diameter_m": 0.06,
                                                            "height_m": 0.06}]}}},
         "scene.items", "diameter_m: with kinds"),
        ({"scene": {"items": {"kinds": [{"shape": "carton", "size_m": [0.40, 0.06, 0.05]}]}}},
         "scene", "does not fit the box's inner floor"),
        ({"scene": {"items": {"kinds": [{"shape": "carton", "size_m": [0.10, 0.06, 0.045]}]}}},
         "scene.items.kinds[0]", "too low for walls of 0.04 m"),
        ({"scene": {"items": {"height_m": 0.045}}}, "scene.items", "held with its fingertips"),
        ({"scene": {"items": {"kinds": [{"shape": "cylinder", "diameter_m": 0.06, "height_m": 0.06,
                                         "weight": 0}]}}}, "scene.items.kinds.0.weight", "greater than 0"),
        ({"scene": {"items": {"order": "sorted"}}}, "scene.items.order", "'random' or 'cycle'"),
        ({"task": {"max_layers": 5}}, "task.max_layers", "less than or equal to 4"),
        ({"task": {"max_layers": 0}}, "task.max_layers", "greater than or equal to 1"),
        ({"scene": {"box": {"wall_height_m": 0.25}}}, "scene.box.wall_height_m", "less than or equal to 0.2"),
        ({"strategy": {"support": {"min_share": 1.5}}}, "strategy.support.min_share", "less than or equal to 1"),
        ({"strategy": {"support": {"tolerance_m": float("nan")}}}, "strategy.support.tolerance_m", "finite"),
        ({"task": {"max_layers": 2}}, "task.max_layers", "a second layer never fits"),
        ({"task": {"max_layers": 2}, "scene": {"box": {"wall_height_m": 0.10, "fill_height_m": 0.12}}},
         "scene.box.wall_height_m", "lower the walls to 0.092 m"),
        ({"task": {"max_layers": 2, "mode": "reorganize"}, "scene": {"box": {"wall_height_m": 0.09,
                                                                             "fill_height_m": 0.12}}},
         "task.max_layers", "from the conveyor alone"),
    ],
)
def test_bad_values_name_the_key_and_the_reason(data, key, reason):
    with pytest.raises(ConfigError) as caught:
        parse_scenario(data)
    message = str(caught.value)
    assert key in message
    assert reason in message


def test_overrides_are_validated_like_the_file(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "t"\n[controller]\ndamping_ratio = 0.8\n')
    config = load_scenario(path, ["controller.k_high_n_per_m=1500", "scene.items.count=3"])
    assert config.controller.k_high_n_per_m == 1500.0
    assert config.controller.damping_ratio == 0.8
    assert config.scene.items.count == 3
    with pytest.raises(ConfigError, match="controller.k_low_n_per_m"):
        load_scenario(path, ["controller.k_low_n_per_m=-1"])
    with pytest.raises(ConfigError, match="expected key=value"):
        apply_overrides({}, ["controller.k_low_n_per_m"])
    with pytest.raises(ConfigError, match="not found"):
        load_scenario(tmp_path / "missing.toml")
    (tmp_path / "broken.toml").write_text("[controller\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scenario(tmp_path / "broken.toml")


def test_cli_rejects_a_bad_value_before_simulating(monkeypatch, capsys):
    import cobot_fill.demo as demo

    def must_not_run(*_args, **_kwargs):
        raise AssertionError("the simulation started despite an invalid config")

    monkeypatch.setattr(demo, "run_demo", must_not_run)
    code = main(["demo", "--set", "controller.translational_stiffness_n_per_m=[1400, 1400, nan]"])
    assert code == 2
    err = capsys.readouterr().err
    assert "controller.translational_stiffness_n_per_m.2" in err and "finite" in err


def test_cli_validate(capsys):
    assert main(["validate", str(scenes_dir() / "default.toml")]) == 0
    assert "valid" in capsys.readouterr().out
    assert main(["validate", str(scenes_dir() / "default.toml"), "--set", "seed=-1"]) == 2
    assert "seed" in capsys.readouterr().err


def test_config_is_json_serializable():
    dumped = json.loads(parse_scenario({}).model_dump_json())
    assert dumped["controller"]["k_high_n_per_m"] == 1400.0


def test_cli_run_rejects_a_bad_set_before_simulating(monkeypatch, capsys):
    import cobot_fill.cell as cell

    def must_not_run(*_args, **_kwargs):
        raise AssertionError("the simulation started despite an invalid --set")

    monkeypatch.setattr(cell, "World", must_not_run)
    code = main(["run", str(scenes_dir() / "autonomous.toml"), "--set", "controller.k_high_n_per_m=-5"])
    assert code == 2
    assert "controller.k_high_n_per_m" in capsys.readouterr().err


def test_cli_validate_fails_on_a_bad_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[task]\nmax_retries = 99\n")
    assert main(["validate", str(bad)]) == 2
    assert "task.max_retries" in capsys.readouterr().err
    assert main(["validate", str(tmp_path / "missing.toml")]) != 0


def test_a_scenario_includes_others_in_order_and_its_own_keys_win(tmp_path):
    (tmp_path / "base.toml").write_text('name = "base"\n[controller]\nk_low_n_per_m = 150.0\ndamping_ratio = 0.9\n')
    (tmp_path / "tuned.toml").write_text("[controller]\nk_low_n_per_m = 250.0\n")
    (tmp_path / "s.toml").write_text('include = ["base.toml", "tuned.toml"]\nseed = 4\n[controller]\n'
                                     'k_high_n_per_m = 1300.0\n')
    config = load_scenario(tmp_path / "s.toml")
    assert (config.name, config.seed) == ("base", 4)
    assert config.controller.k_low_n_per_m == 250.0  # the later include wins over the earlier
    assert config.controller.damping_ratio == 0.9 and config.controller.k_high_n_per_m == 1300.0
    assert load_scenario(tmp_path / "s.toml", ["controller.k_low_n_per_m=99"]).controller.k_low_n_per_m == 99


@pytest.mark.parametrize("text, message", [
    ('include = "base.toml"\n', "include: expected a list of file names"),
    ('include = ["missing.toml"]\n', "include missing.toml"),
    ('include = ["s.toml"]\n', "includes itself"),
    ('include = ["loop.toml"]\n', "includes itself"),
    ('include = ["bad.toml"]\n', "controller.k_low_n_per_m"),
])
def test_bad_includes_name_the_file_and_the_reason(tmp_path, text, message):
    (tmp_path / "loop.toml").write_text('include = ["s.toml"]\n')
    (tmp_path / "bad.toml").write_text("[controller]\nk_low_n_per_m = -1.0\n")
    (tmp_path / "s.toml").write_text(text)
    with pytest.raises(ConfigError) as error:
        load_scenario(tmp_path / "s.toml")
    assert str(error.value).startswith(str(tmp_path / "s.toml")) and message in str(error.value)


def test_a_layered_box_holds_its_items_deeper_and_its_stacks_higher():
    one = parse_scenario({})
    layered = parse_scenario({"task": {"max_layers": 2}, "scene": {"box": {"wall_height_m": 0.09,
                                                                           "fill_height_m": 0.12}}})
    assert one.fingertips_clear_m == 0.04 and one.stack_height_m == 0.06 and one.fill_height_m == 0.04
    assert layered.fingertips_clear_m == 0.0 and layered.stack_height_m == pytest.approx(0.12)
    # The fingers may go below the wall tops now: a 5 cm item in 9 cm walls is held.
    assert parse_scenario({"task": {"max_layers": 2}, "scene": {"items": {"height_m": 0.05}, "box": {
        "wall_height_m": 0.08, "fill_height_m": 0.10}}}).scene.items.height_m == 0.05


def test_without_kinds_the_single_kind_keys_are_one_cylinder():
    items = parse_scenario({"scene": {"items": {"diameter_m": 0.05, "height_m": 0.07, "count": 3}}}).scene.items
    (kind,) = items.item_kinds
    assert (kind.shape, kind.diameter_m, kind.height, kind.grasp_width_m) == ("cylinder", 0.05, 0.07, 0.05)
    assert items.stream(seed=5) == (0, 0, 0)


def test_a_mixed_stream_is_seeded_and_follows_the_weights():
    kinds = [{"shape": "cylinder", "diameter_m": 0.05, "height_m": 0.06, "weight": 3.0},
             {"shape": "carton", "size_m": [0.10, 0.06, 0.05], "mass_kg": 0.2, "weight": 1.0}]
    config = parse_scenario({"scene": {"items": {"count": 200, "kinds": kinds}, "box": {"wall_height_m": 0.03}}})
    items = config.scene.items
    assert items.item_kinds[1].length_m == 0.10 and items.item_kinds[1].height == 0.05
    stream = items.stream(seed=1)
    assert stream == items.stream(seed=1) and stream != items.stream(seed=2)
    assert 0.65 < stream.count(0) / len(stream) < 0.85  # weights 3 : 1
    cyclic = parse_scenario({"scene": {"items": {"count": 5, "order": "cycle", "kinds": kinds},
                                       "box": {"wall_height_m": 0.03}}}).scene.items
    assert cyclic.stream(seed=1) == (0, 1, 0, 1, 0)


def test_the_grasp_rules_are_the_validators_bounds():
    """The rules of :mod:`cobot_fill.grasp` decide, each on its bound: the widest item, the shallowest grasp
    over walls, the hand's body over a layered box's walls."""
    from cobot_fill import grasp

    assert grasp.GRASP_MAX_WIDTH_M == pytest.approx(0.075) and grasp.hand_grasps(grasp.GRASP_MAX_WIDTH_M)
    assert not grasp.hand_grasps(grasp.GRASP_MAX_WIDTH_M + 1e-6)
    cylinder = {"shape": "cylinder", "diameter_m": grasp.GRASP_MAX_WIDTH_M, "height_m": 0.06}
    parse_scenario({"scene": {"items": {"kinds": [cylinder]}}})
    with pytest.raises(ConfigError, match="wider than the Franka Hand grasps"):
        parse_scenario({"scene": {"items": {"kinds": [{**cylinder, "diameter_m": 0.0755}]}}})
    # 6 cm under 4 cm walls: the gripper's 18 mm; 4.8 cm: the 6 mm the fingertips leave, just enough.
    assert grasp.grasp_depth_m(0.06, 0.018, 0.04) == pytest.approx(0.018)
    assert grasp.grasp_depth_m(0.048, 0.018, 0.04) == pytest.approx(grasp.MIN_GRASP_DEPTH_M)
    assert grasp.grasp_holds(grasp.MIN_GRASP_DEPTH_M) and not grasp.grasp_holds(0.005)
    assert parse_scenario({"scene": {"items": {"height_m": 0.048}}}).scene.items.height_m == 0.048
    with pytest.raises(ConfigError, match="less than the 6 mm a grasp needs"):
        parse_scenario({"scene": {"items": {"height_m": 0.047}}})
    # Layers: a 6 cm item held 18 mm deep brings the hand's body to 0.097 m; walls of 0.092 m are the most.
    assert grasp.hand_over_floor_m(0.06, 0.018) == pytest.approx(0.097)
    assert grasp.hand_clears_walls(0.097, 0.092) and not grasp.hand_clears_walls(0.097, 0.0925)
    layered = {"task": {"max_layers": 2}, "scene": {"box": {"wall_height_m": 0.092, "fill_height_m": 0.12}}}
    assert parse_scenario(layered).layered
    with pytest.raises(ConfigError, match="lower the walls to 0.092 m"):
        parse_scenario({**layered, "scene": {"box": {"wall_height_m": 0.0925, "fill_height_m": 0.12}}})


def test_the_item_stream_is_the_seeded_draw_of_its_own_module():
    """``scene.items.stream`` is :func:`~cobot_fill.config.item_stream.kind_stream` on the kinds' weights,
    and draws the same kinds for the same seed as before the config was split (pinned)."""
    from cobot_fill.config import kind_stream

    kinds = [{"shape": "cylinder", "diameter_m": 0.05, "height_m": 0.06, "weight": 3.0},
             {"shape": "carton", "size_m": [0.10, 0.06, 0.05], "mass_kg": 0.2, "weight": 1.0}]
    items = parse_scenario({"scene": {"items": {"count": 12, "kinds": kinds}, "box": {"wall_height_m": 0.03}}}
                           ).scene.items
    assert items.stream(1) == kind_stream([3.0, 1.0], 12, "random", 1) == (0, 0, 1, 1, 0, 0, 0, 0, 0, 1, 0, 0)
    assert items.stream(7) == (1, 0, 0, 1, 1, 0, 1, 0, 0, 0, 0, 0)
    assert load_scenario(scenes_dir() / "mixed.toml").scene.items.stream(2) == (
        0, 0, 0, 1, 1, 1, 0, 3, 2, 2, 2, 2, 1, 2, 1, 0)
    assert kind_stream([1.0, 1.0, 1.0], 4, "cycle", 9) == (0, 1, 2, 0)
    assert kind_stream([2.0], 3, "random", 9) == (0, 0, 0)
    with pytest.raises(ValueError, match="order 'sorted'"):
        kind_stream([1.0, 1.0], 3, "sorted", 0)
    with pytest.raises(ValueError, match="no kinds"):
        kind_stream([], 3, "random", 0)


def test_franka_constants_are_read_only():
    """The shared arrays of :mod:`cobot_fill.franka` (the config's defaults and bounds come from them) cannot
    be written into; arithmetic on them gives new arrays."""
    import numpy as np

    from cobot_fill import franka

    for name in ("TAU_MAX", "Q_MIN", "Q_MAX", "DQ_MAX", "Q_READY"):
        array = getattr(franka, name)
        assert array.dtype == np.float64 and array.shape == (7,) and not array.flags.writeable, name
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 0.0
    scaled = franka.TAU_MAX * 0.5
    scaled[0] = 1.0
    assert franka.TAU_MAX[0] == 87.0
    assert parse_scenario({}).robot.initial_q_rad == tuple(float(v) for v in franka.Q_READY)


def test_the_config_reaches_no_layer_and_its_old_module_names_the_same_objects():
    """Importing the config (and its old ``models`` module) runs none of the simulator, the task, the
    controller or mujoco; ``cobot_fill.config.models`` holds the very objects :mod:`cobot_fill.config`
    exports; every section's module stays short (250 lines)."""
    import subprocess
    import sys
    from pathlib import Path

    import cobot_fill.config as config
    import cobot_fill.config.models as models

    probe = ("import sys, cobot_fill.config, cobot_fill.config.models, cobot_fill.grasp\n"
             "print(' '.join(m for m in sys.modules if m == 'mujoco' or m.startswith(('cobot_fill.sim', "
             "'cobot_fill.task', 'cobot_fill.control', 'cobot_fill.planning', 'cobot_fill.strategy', "
             "'cobot_fill.perception'))))")
    reached = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert reached.strip() == ""
    assert set(models.__all__) <= set(config.__all__)
    assert all(getattr(models, name) is getattr(config, name) for name in models.__all__)
    for path in Path(config.__file__).parent.glob("*.py"):
        assert len(path.read_text().splitlines()) <= 250, path.name
