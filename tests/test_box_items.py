"""Items of a mixed catalogue in the box (perception/items.py CatalogueItemDetector, on the height map of
perception/heightmap.py): cylinders and cartons found, named and located, touching ones told apart."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cobot_fill.experiments import perception_eval as ev
from cobot_fill.perception.heightmap import Heightmap, filled
from cobot_fill.perception.items import CatalogueItemDetector, CatalogueKind
from cobot_fill.strategy.box import BoxGeometry

KINDS = [CatalogueKind("circle", 0.05, 0.05, 0.06), CatalogueKind("circle", 0.07, 0.07, 0.06),
         CatalogueKind("rectangle", 0.100, 0.055, 0.055), CatalogueKind("rectangle", 0.120, 0.065, 0.060)]
RES = 0.002


def _synthetic(items, length=0.305, width=0.245):
    """A noiseless height map of (kind, x, y, yaw) items standing on the floor."""
    rows, cols = int(round(width / RES)), int(round(length / RES))
    x, y = np.meshgrid((np.arange(cols) + 0.5) * RES, (np.arange(rows) + 0.5) * RES)
    heights = np.zeros((rows, cols))
    for kind, cx, cy, yaw in items:
        k = KINDS[kind]
        if k.shape == "circle":
            inside = np.hypot(x - cx, y - cy) <= k.length_m / 2
        else:
            c, s = math.cos(yaw), math.sin(yaw)
            inside = (np.abs(c * (x - cx) + s * (y - cy)) <= k.length_m / 2) & (
                np.abs(-s * (x - cx) + c * (y - cy)) <= k.width_m / 2)
        heights[inside] = k.height_m
    return Heightmap(heights, RES)


def _explain(items):
    detector = CatalogueItemDetector(KINDS, box=BoxGeometry(0.305, 0.245))
    return sorted(detector.explain(_synthetic(items)), key=lambda f: (f[1], f[2]))


def test_a_row_of_touching_cartons_is_told_apart():
    """Three 100 x 55 mm cartons side by side with no gap, flush with the wall, and a 120 x 65 mm one end
    on against them: one patch of tops for the first three, four cartons found."""
    truth = [(2, 0.0275, 0.05, math.pi / 2), (2, 0.0825, 0.05, math.pi / 2), (2, 0.1375, 0.05, math.pi / 2),
             (3, 0.225, 0.0325, 0.0)]
    found = _explain(truth)
    assert [f[0] for f in found] == [2, 2, 2, 3]
    for (_, x, y, yaw), (_, fx, fy, fyaw) in zip(truth, found, strict=True):
        assert math.dist((x, y), (fx, fy)) < 0.0025  # about a cell where the seams are unseen
        assert abs(math.remainder(fyaw - yaw, math.pi)) < math.radians(2.0)


def test_a_cylinder_against_a_carton_of_its_height_and_one_inside_nothing():
    truth = [(1, 0.035, 0.035, 0.0), (3, 0.13, 0.0325, 0.0), (0, 0.25, 0.2, 0.0)]
    found = _explain(truth)
    assert [f[0] for f in found] == [1, 3, 0]
    assert all(math.dist(t[1:3], f[1:3]) < 0.0015 for t, f in zip(truth, found, strict=True))
    assert _explain([]) == []


def test_the_edge_term_is_what_splits_a_row():
    """The check of the score: without the ring's edge term (every placement that fits scores alike), the
    row of three cartons is not found where it stands."""
    truth = [(2, 0.0275, 0.05, math.pi / 2), (2, 0.0825, 0.05, math.pi / 2), (2, 0.1375, 0.05, math.pi / 2)]
    detector = CatalogueItemDetector(KINDS, box=BoxGeometry(0.305, 0.245))
    original = detector._maps

    def no_edges(level, template, window=None):
        maps = original(level, template, window)
        maps.edge[:] = 1.0
        return maps

    detector._maps = no_edges
    found = sorted(detector.explain(_synthetic(truth)), key=lambda f: f[1])
    assert len(found) < 3 or max(math.dist(t[1:3], f[1:3]) for t, f in zip(truth, found, strict=False)) > 0.005


def test_sampling_holes_are_filled_and_a_hidden_band_is_not():
    heights = np.full((6, 8), 0.06)
    heights[2, 3] = np.nan              # a cell no pixel fell in: seen on both sides
    heights[:, 6:] = np.nan             # the floor behind an item, two cells wide
    out = filled(heights)
    assert out[2, 3] == pytest.approx(0.06)
    assert np.isnan(out[:, 6:]).all()


@pytest.mark.parametrize("packed", [True, False])
def test_mixed_items_in_the_box_found_named_and_located(packed):
    """Rendered scenes with noise: rows of touching items (packed) or items scattered at any yaw."""
    scores = ev.eval_box_items(range(3), packed=packed)
    assert sum(s.expected for s in scores) >= 18
    for s in scores:
        assert (s.found, s.wrong_kind, s.false_positives) == (s.expected, 0, 0), s
        assert s.max_center_m <= (0.004 if packed else 0.0015), s
        assert s.max_yaw_deg <= (3.0 if packed else 1.0), s


def test_the_scores_catch_a_detector_that_lacks_a_kind(monkeypatch):
    """The check of the scene scores: a detector whose catalogue lacks the large carton misses or misnames
    the large cartons of the scene."""
    original = CatalogueItemDetector.__init__

    def without_large_carton(self, kinds, **kwargs):
        original(self, [k if k.length_m != 0.120 else CatalogueKind("rectangle", 0.2, 0.07, 0.1) for k in kinds],
                 **kwargs)

    monkeypatch.setattr(CatalogueItemDetector, "__init__", without_large_carton)
    (score,) = ev.eval_box_items([0], packed=True)
    assert score.found < score.expected or score.wrong_kind > 0 or score.false_positives > 0


def test_the_contact_map_places_the_items_outlines_to_3_mm():
    over, under = ev.eval_contact_map(range(2))
    assert over <= 0.003 and under <= 0.003, (over, under)


def test_the_contact_map_check_catches_holes_filled_with_the_median(monkeypatch):
    """The check of the contact map's check: built from the map with its holes filled (an edge's hole can
    take the top's height), items grow by a cell and more."""
    from cobot_fill.perception import Perception
    from cobot_fill.perception.heightmap import contact_heights

    def filled_map(self, frame, box):
        heightmap = self.box_heightmap(frame, box, fill_holes=True)
        return contact_heights(heightmap), heightmap.resolution_m

    monkeypatch.setattr(Perception, "contact_map", filled_map)
    over, _ = ev.eval_contact_map(range(2))
    assert over > 0.003
