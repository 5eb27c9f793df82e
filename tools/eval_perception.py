#!/usr/bin/env python3
"""Perception accuracy over a seeded set of scenes, against simulator ground truth.

    python tools/eval_perception.py [--json] [--trials 40] [--seed 0]

Prints: the ArUco pick pose error (position, angle) over random conveyor poses; the box pose error over
random box poses, with and without camera noise; the occupancy grid's fraction of correct cells over
random arrangements (and the fraction never observed); the removed-item and arm cases; item detection
(found / expected, false positives, centre error) over random arrangements; the item at the pick
station (shape, size, height, centre, a carton's yaw, its kind named) per kind of item; mixed items in
the box (scenes/mixed.toml's cylinders and cartons, found, named, centre and a carton's yaw), packed in
touching rows and scattered at any yaw; the contact map's outlines against the items'; the fused
height map of a box of cartons in two layers (cells within 5 mm of the surface).

Targets (``docs/perception.md``'s table), printed with their verdicts, PASS, FAIL or NOT MEASURED, and in
``--json`` as ``targets`` (true, false, null): the ArUco pick pose within 3 mm and 2 deg and the box pose
within 5 mm and 1 deg, with and without noise, none missed; the marker not found when covered or out of
view, the box not found half out of view; >= 95 % of the grid's cells correct in every scene; a removed
item's cells below p 0.2 after one request; the arm over the box transient (not static, the free cells
under it at most p 0.5); every item in the box found, no false positive, centres within 5 mm; the item at
the pick station (each kind, with and without noise) within 3 mm (size, height, centre) and 2 deg (a
carton's yaw), none missed, every kind named; >= 95 % of the fused height map's cells within 5 mm in
every scene. The exit code is 0 only when every target passes, 1 on a miss or a target not measured.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from cobot_fill.experiments import perception_eval as ev
from cobot_fill.experiments.verdicts import Verdict, at_least, at_most, every, report_verdicts

NOISE_KEYS = ("no_noise", "noise")


def measure(n: int, seed: int) -> dict:
    """Every figure of the evaluation (the keys of ``--json``), ``n`` scenes per case from ``seed``."""
    start = time.perf_counter()
    result: dict = {}
    for noise in (False, True):
        key = "noise" if noise else "no_noise"
        aruco = ev.eval_aruco(n, seed, noise=noise)
        box = ev.eval_box(n, seed + 1, noise=noise)
        result[f"aruco_{key}"] = {"max_position_mm": 1e3 * aruco.max_position_m,
                                  "mean_position_mm": 1e3 * float(np.mean(aruco.position_m)),
                                  "max_angle_deg": aruco.max_angle_deg, "missed": aruco.missed, "trials": n}
        result[f"box_{key}"] = {"max_position_mm": 1e3 * box.max_position_m,
                                "mean_position_mm": 1e3 * float(np.mean(box.position_m)),
                                "max_angle_deg": box.max_angle_deg, "missed": box.missed, "trials": n}
    result["aruco_not_found_cases"] = ev.aruco_not_found_cases()
    result["box_half_out_of_view_found"] = ev.box_half_out_of_view_found()
    grid = ev.eval_grid(range(seed, seed + n))
    result["grid"] = {"min_correct": min(g.correct_fraction for g in grid),
                      "mean_correct": float(np.mean([g.correct_fraction for g in grid])),
                      "mean_unobserved": float(np.mean([g.unknown_fraction for g in grid])),
                      "all_static": all(g.static for g in grid), "scenes": n}
    result["grid_removal"] = ev.grid_after_removal(seed)
    result["grid_arm"] = ev.grid_with_arm(seed)
    items = ev.eval_items(range(seed, seed + n))
    result["items"] = {"found": sum(s.found for s in items), "expected": sum(s.expected for s in items),
                       "false_positives": sum(s.false_positives for s in items),
                       "max_error_mm": 1e3 * max(s.max_error_m for s in items), "scenes": n}
    result["belt_items"] = {}
    for noise in (False, True):
        result["belt_items"]["noise" if noise else "no_noise"] = [
            {"kind": e.label, "trials": e.trials, "missed": e.missed, "wrong_kind": e.wrong_kind,
             "max_size_mm": 1e3 * e.max_size_m, "max_height_mm": 1e3 * e.max_height_m,
             "max_center_mm": 1e3 * e.max_center_m, "max_yaw_deg": e.max_yaw_deg}
            for e in ev.eval_belt_items(n, seed + 2, noise=noise)]
    result["box_items"] = {}
    for packed in (True, False):
        scores = ev.eval_box_items(range(seed, seed + max(n // 2, 1)), packed=packed)
        result["box_items"]["packed" if packed else "scattered"] = {
            "found": sum(s.found for s in scores), "expected": sum(s.expected for s in scores),
            "wrong_kind": sum(s.wrong_kind for s in scores), "false_positives": sum(s.false_positives for s in scores),
            "max_center_mm": 1e3 * max(s.max_center_m for s in scores),
            "max_yaw_deg": max(s.max_yaw_deg for s in scores), "scenes": len(scores)}
    over, under = ev.eval_contact_map(range(seed, seed + max(n // 4, 1)))
    result["contact_map"] = {"max_taken_outside_mm": 1e3 * over, "max_free_inside_mm": 1e3 * under,
                             "scenes": max(n // 4, 1)}
    heights = ev.eval_heightmap(range(seed, seed + max(n // 4, 1)))
    result["heightmap"] = {"min_within_5mm": min(h.within_5mm for h in heights),
                           "mean_within_5mm": float(np.mean([h.within_5mm for h in heights])),
                           "mean_unseen": float(np.mean([h.unseen for h in heights])),
                           "all_static": all(h.static for h in heights), "scenes": len(heights)}
    result["wall_time_s"] = time.perf_counter() - start
    return result


def _pose_within(pose: dict | None, mm: float, deg: float) -> Verdict:
    if pose is None:
        return None
    return every([at_most(pose["max_position_mm"], mm), at_most(pose["max_angle_deg"], deg), pose["missed"] == 0])


def _belt_item_within(row: dict) -> Verdict:
    return every([*(at_most(row[k], 3.0) for k in ("max_size_mm", "max_height_mm", "max_center_mm")),
                  at_most(row["max_yaw_deg"], 2.0), row["missed"] == 0, row["wrong_kind"] == 0])


def targets(result: dict) -> dict[str, Verdict]:
    """The perception issue's checks over :func:`measure`'s figures: True PASS, False FAIL, None NOT MEASURED
    (a figure missing or NaN)."""
    checks: dict[str, Verdict] = {}
    for key in NOISE_KEYS:
        checks[f"ArUco pick pose ({key}): within 3 mm and 2 deg, none missed"] = _pose_within(
            result.get(f"aruco_{key}"), 3.0, 2.0)
        checks[f"box pose ({key}): within 5 mm and 1 deg, none missed"] = _pose_within(
            result.get(f"box_{key}"), 5.0, 1.0)
    cases = result.get("aruco_not_found_cases")
    checks["marker not found when covered or out of view"] = None if cases is None else not any(cases.values())
    half = result.get("box_half_out_of_view_found")
    checks["box not found when half out of view"] = None if half is None else not half
    grid = result.get("grid") or {}
    checks["occupancy grid: >= 95 % of cells correct in every scene"] = at_least(grid.get("min_correct"), 0.95)
    after = (result.get("grid_removal") or {}).get("max_after")
    checks["removed item: its cells below p 0.2 after one request"] = None if after is None else after < 0.2
    arm = result.get("grid_arm")
    checks["arm over the box: transient (not static, free cells under it at most p 0.5)"] = None if arm is None else (
        every([not arm["static"], at_most(arm.get("max_p_free_cells_under_arm"), 0.5)]))
    items = result.get("items")
    checks["items in the box: all found, no false positive, centres within 5 mm"] = None if items is None else every(
        [items["found"] == items["expected"], items["false_positives"] == 0, at_most(items.get("max_error_mm"), 5.0)])
    belt = result.get("belt_items") or {}
    for key in NOISE_KEYS:
        rows = belt.get(key)
        checks[f"item at the pick station ({key}): within 3 mm and 2 deg, none missed, every kind named"] = (
            None if rows is None else every(_belt_item_within(r) for r in rows))
    heights = result.get("heightmap") or {}
    checks["fused height map: >= 95 % of cells within 5 mm in every scene"] = at_least(
        heights.get("min_within_5mm"), 0.95)
    return checks


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    n, seed = args.trials, args.seed
    result = measure(n, seed)
    result["targets"] = targets(result)
    if args.json:
        print(json.dumps(result, indent=2))
        return report_verdicts(result["targets"], json_mode=True)
    print(f"perception accuracy, {n} scenes per case (seed {seed}), {result['wall_time_s']:.0f} s")
    for key in ("no_noise", "noise"):
        a, b = result[f"aruco_{key}"], result[f"box_{key}"]
        print(f"  {key:>8}  ArUco pick pose: max {a['max_position_mm']:.2f} mm (mean {a['mean_position_mm']:.2f}),"
              f" {a['max_angle_deg']:.2f} deg, missed {a['missed']}   (targets 3 mm, 2 deg)")
        print(f"  {key:>8}  box pose:        max {b['max_position_mm']:.2f} mm (mean {b['mean_position_mm']:.2f}),"
              f" {b['max_angle_deg']:.2f} deg, missed {b['missed']}   (targets 5 mm, 1 deg)")
    print(f"  marker found when covered / out of view: {result['aruco_not_found_cases']}")
    print(f"  box found when half out of view: {result['box_half_out_of_view_found']}")
    g = result["grid"]
    print(f"  occupancy grid: correct cells min {100 * g['min_correct']:.1f} %, mean {100 * g['mean_correct']:.1f} %,"
          f" never observed {100 * g['mean_unobserved']:.1f} %, all static {g['all_static']}  (target 95 %)")
    print(f"  removed item: p {result['grid_removal']['min_before']:.2f} -> {result['grid_removal']['max_after']:.2f}"
          f" within one request;  arm above the box: {result['grid_arm']}")
    i = result["items"]
    print(f"  items: {i['found']}/{i['expected']} found, {i['false_positives']} false positives, max centre error"
          f" {i['max_error_mm']:.2f} mm  (target 5 mm)")
    print(f"  item at the pick station, {n} trials per kind (targets 3 mm, 2 deg):")
    for key, rows in result["belt_items"].items():
        for r in rows:
            print(f"  {key:>8}  {r['kind']:<26} size {r['max_size_mm']:.2f} mm, height {r['max_height_mm']:.2f} mm,"
                  f" centre {r['max_center_mm']:.2f} mm, yaw {r['max_yaw_deg']:.2f} deg; missed {r['missed']},"
                  f" wrong kind {r['wrong_kind']}")
    for key, r in result["box_items"].items():
        print(f"  mixed items in the box, {key:>9}, {r['scenes']} scenes: {r['found']}/{r['expected']} found,"
              f" wrong kind {r['wrong_kind']}, false positives {r['false_positives']}, centre"
              f" {r['max_center_mm']:.2f} mm, carton yaw {r['max_yaw_deg']:.2f} deg")
    c = result["contact_map"]
    print(f"  contact map, {c['scenes']} scattered scenes: taken up to {c['max_taken_outside_mm']:.1f} mm outside an"
          f" item, free up to {c['max_free_inside_mm']:.1f} mm inside one")
    h = result["heightmap"]
    print(f"  fused height map, {h['scenes']} two-layer carton scenes: cells within 5 mm min"
          f" {100 * h['min_within_5mm']:.1f} %, mean {100 * h['mean_within_5mm']:.1f} %, unseen"
          f" {100 * h['mean_unseen']:.1f} %, all static {h['all_static']}  (target 95 %)")
    return report_verdicts(result["targets"], json_mode=False)


if __name__ == "__main__":
    sys.exit(main())
