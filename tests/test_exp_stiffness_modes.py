"""The paper's Fig. 10 on a small fixed seed set (the full run: tools/exp_stiffness_modes.py).

Seeds 2, 5 and 4 give lateral misalignments of 3.9, 12.1 and 14.1 mm. With the adaptive ellipsoid
(soft across the slide) the item squeezes past the neighbour into the slot every time; stiff in every
direction it jams on the neighbour once the misalignment is large (from about 12 mm).
"""

from __future__ import annotations

import numpy as np
import pytest

from cobot_fill.experiments.stiffness_modes import run_experiment

SEEDS = (2, 5, 4)
#: Six insertions: ``-m slow``.
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def experiment():
    return run_experiment(SEEDS, modes=("adaptive", "stiff"))  # the tool runs the compliant mode too


def test_adaptive_inserts_every_time_and_beats_stiff(experiment):
    rates = experiment["success_rate"]
    print("success rates:", rates)
    assert rates["adaptive"] >= 0.9
    assert rates["adaptive"] > rates["stiff"]
    misalignments = [t["misalignment_m"] for t in experiment["trials"] if t["mode"] == "adaptive"]
    np.testing.assert_allclose(misalignments, [0.0039, 0.0121, 0.0141], atol=1e-4)


def test_stiff_failures_jam_short_of_the_end_wall(experiment):
    stiff = [t for t in experiment["trials"] if t["mode"] == "stiff"]
    assert stiff[0]["success"]  # 3.9 mm: no contact with the neighbour worth the name
    for trial in stiff[1:]:
        assert not trial["success"]
        assert trial["slide_outcome"] == "contact"  # it met contact: on the neighbour, not the wall
    for trial in experiment["trials"]:
        if trial["success"]:
            assert abs(trial["final_gap_to_end_wall_m"]) <= 0.002
            assert abs(trial["final_x_offset_m"]) <= 0.005
