"""A box filled in two layers, simulated: cartons on the floor of a small box, then on their tops
(scenes/two_layers.toml in a box of 0.205 x 0.125 m inside, six cartons of 5 and 6 cm width).

What must hold for every placement, under every condition (a seed, the box moved by a fraction of a
millimetre or turned by a fraction of a milliradian): the judge calls it a success, it ends upright (its
tilt under ``task.placement_max_tilt_deg``) on its layer's surface, nothing pushes it off later, the
impedance law stays within Franka's limits and the run ends normally. Which goals the planner takes, and
so how many cartons each layer gets, is left to the conditions: round-off moves them (a carton that
settles 2 mm further along y changes what the height map reads of a row).

The suite runs three conditions, one of them in the default run and the other two with ``-m slow``;
``--layer-conditions=all`` runs all of :data:`CONDITIONS` (seeds 0-2 and eight box shifts of 0.05-0.2 mm and
0.2 mrad; every condition but seed0 is ``slow``).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ITEM_WAIT_S

from cobot_fill.cell import Cell
from cobot_fill.config import load_scenario
from cobot_fill.paths import scenes_dir
from cobot_fill.task.recording import record_task
from cobot_fill.task.report import build_report
from cobot_fill.viz.reader import read_blueprint_views, read_rows

SMALL_BOX = ["scene.box.inner_length_m=0.205", "scene.box.inner_width_m=0.125", "scene.items.count=6",
             f"task.item_wait_s={ITEM_WAIT_S}"]
#: The scenario's box pose (scenes/two_layers.toml: the default box's).
BOX_X_M, BOX_Y_M = 0.50, 0.10
#: (seed, box shift along x [m], along y [m], turn [rad]).
CONDITIONS = {
    "seed0": (0, 0.0, 0.0, 0.0), "seed1": (1, 0.0, 0.0, 0.0), "seed2": (2, 0.0, 0.0, 0.0),
    "x+0.05mm": (0, 0.05e-3, 0.0, 0.0), "x-0.05mm": (0, -0.05e-3, 0.0, 0.0),
    "y+0.1mm": (0, 0.0, 0.1e-3, 0.0), "y-0.1mm": (0, 0.0, -0.1e-3, 0.0),
    "x+0.2mm": (0, 0.2e-3, 0.0, 0.0), "y+0.2mm": (0, 0.0, 0.2e-3, 0.0),
    "yaw+0.2mrad": (0, 0.0, 0.0, 0.2e-3), "yaw-0.2mrad": (0, 0.0, 0.0, -0.2e-3),
}
#: The suite's conditions: the scenario as it is, another seed (one whose stream puts a carton beside a
#: stack of two), and the box 0.2 mm off. Only the first is in the default run; the others are ``slow``
#: (``python -m pytest -m slow``).
SUITE = ("seed0", "seed1", "y+0.2mm")
FAST = ("seed0",)
CARTON_HEIGHT_M = 0.05


def pytest_generate_tests(metafunc):
    if "condition" in metafunc.fixturenames:
        chosen = metafunc.config.getoption("layer_conditions")
        names = list(CONDITIONS) if chosen == "all" else list(SUITE) if chosen == "suite" else chosen.split(",")
        unknown = [n for n in names if n not in CONDITIONS]
        if unknown:
            raise pytest.UsageError(f"--layer-conditions: unknown {unknown}; known: {list(CONDITIONS)}, all, suite")
        metafunc.parametrize("condition", [pytest.param(n, marks=() if n in FAST else pytest.mark.slow, id=n)
                                           for n in names], scope="module")


def small_two_layers_config(condition: str):
    seed, dx, dy, dyaw = CONDITIONS[condition]
    return load_scenario(scenes_dir() / "two_layers.toml",
                         [*SMALL_BOX, f"seed={seed}", f"scene.box.center_x_m={BOX_X_M + dx!r}",
                          f"scene.box.center_y_m={BOX_Y_M + dy!r}", f"scene.box.yaw_rad={dyaw!r}"])


@pytest.fixture(scope="module")
def layer_run(condition, request):
    if condition == "seed0":  # recorded for the recording's test (a recording changes nothing of the run)
        return request.getfixturevalue("small_two_layers_recorded")[0]
    task = Cell(small_two_layers_config(condition))
    task.run(max_sim_s=300.0)
    return build_report(task)


def test_every_carton_stands_upright_on_its_layer(layer_run):
    report = layer_run
    assert report.end_reason in ("no more items", "box full"), report.end_reason
    assert report.placements and {p.layer for p in report.placements} == {0, 1}  # both layers were used
    limit = report.config.task.placement_max_tilt_deg
    for placement in report.placements:
        surface = CARTON_HEIGHT_M * placement.layer
        assert placement.success and placement.on_floor, (placement.item, placement.cause)
        assert placement.settled_bottom_m == pytest.approx(surface, abs=0.004), placement.item
        assert placement.final_bottom_m == pytest.approx(placement.settled_bottom_m, abs=0.002), placement.item
        assert placement.final_tilt_deg < limit, (placement.item, placement.final_tilt_deg)
    assert report.items_in_box == report.items_upright == report.items_placed_robot == len(report.placements)
    assert report.fill_vs_bound is not None and report.fill_vs_bound <= 1.0  # never beats the bound
    assert all(layer.placement_success == layer.placements for layer in report.layers)
    assert report.torque_demand.within_limits


@pytest.fixture(scope="module")
def small_two_layers_recorded(tmp_path_factory):
    task = Cell(small_two_layers_config("seed0"))
    path = tmp_path_factory.mktemp("layers") / "run.rrd"
    recording = record_task(task, path=path)
    task.run(max_sim_s=300.0)
    recording.close()
    return build_report(task), path


def test_the_recording_holds_the_height_map_as_an_image_and_in_3d(small_two_layers_recorded):
    _, path = small_two_layers_recorded
    images = read_rows(path, "heightmap/heights", "DepthImage:buffer")
    points = read_rows(path, "world/box/heightmap", "Points3D:positions")
    assert images and len(points) == len(images)
    last = np.array(points[-1][1])
    assert np.max(last[:, 2]) == pytest.approx(0.10, abs=0.006)  # the second layer's tops
    # The last look came before the last carton: two of the second layer's three stand on the first.
    assert np.mean(np.abs(last[:, 2] - 0.10) < 0.006) > 0.3 and np.mean(np.abs(last[:, 2] - 0.05) < 0.006) > 0.1
    assert ("2D", "height map [mm above the floor]", "/heightmap") in read_blueprint_views(path)
