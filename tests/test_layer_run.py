"""A box filled in two layers, simulated: three cartons on the floor of a small box, three on their tops
(scenes/two_layers.toml in a box of 0.205 x 0.125 m inside)."""

from __future__ import annotations

import numpy as np
import pytest

from cobot_fill.config import load_scenario
from cobot_fill.paths import scenes_dir
from cobot_fill.task.box_filling import BoxFillingTask
from cobot_fill.task.recording import record_task
from cobot_fill.task.report import build_report
from cobot_fill.viz.reader import read_blueprint_views, read_rows


@pytest.fixture(scope="module")
def small_two_layers(tmp_path_factory):
    config = load_scenario(scenes_dir() / "two_layers.toml", ["scene.box.inner_length_m=0.205",
                                                               "scene.box.inner_width_m=0.125",
                                                               "scene.items.count=6"])
    task = BoxFillingTask(config)
    path = tmp_path_factory.mktemp("layers") / "run.rrd"
    recording = record_task(task, path=path)
    task.run(max_sim_s=300.0)
    recording.close()
    return build_report(task), path


def test_the_second_layer_stands_on_the_first(small_two_layers):
    report, _ = small_two_layers
    assert [(layer.placements, layer.placement_success, layer.items_in_box, layer.ideal_items)
            for layer in report.layers] == [(3, 3, 3, 3), (3, 3, 3, 3)]
    assert report.fill_vs_ideal == 1.0
    for placement in report.placements:
        surface = 0.05 * placement.layer  # the cartons are 5 cm high
        assert placement.success and placement.on_floor
        assert placement.settled_bottom_m == pytest.approx(surface, abs=0.004)
        assert placement.final_bottom_m == pytest.approx(placement.settled_bottom_m, abs=0.002)
        assert placement.final_tilt_deg < 1.0
    assert report.torque_demand.within_limits
    assert report.end_reason == "no more items"


def test_the_recording_holds_the_height_map_as_an_image_and_in_3d(small_two_layers):
    _, path = small_two_layers
    images = read_rows(path, "heightmap/heights", "DepthImage:buffer")
    points = read_rows(path, "world/box/heightmap", "Points3D:positions")
    assert images and len(points) == len(images)
    last = np.array(points[-1][1])
    assert np.max(last[:, 2]) == pytest.approx(0.10, abs=0.006)  # the second layer's tops
    # The last look came before the last carton: two of the second layer's three stand on the first.
    assert np.mean(np.abs(last[:, 2] - 0.10) < 0.006) > 0.3 and np.mean(np.abs(last[:, 2] - 0.05) < 0.006) > 0.1
    assert ("2D", "height map [mm above the floor]", "/heightmap") in read_blueprint_views(path)
