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
    import cobot_fill.task.box_filling as box_filling

    def must_not_run(*_args, **_kwargs):
        raise AssertionError("the simulation started despite an invalid --set")

    monkeypatch.setattr(box_filling, "BoxFillingTask", must_not_run)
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
