#!/usr/bin/env python3
"""Packing experiment: fill an empty box item by item with each placing policy, idealized placement.

Each item is planned with Alg. 1 on the current grid, put down at the start and slid along u until it
touches an item or a wall (per-axis stop, :func:`cobot_fill.strategy.ideal.slide_until_contact`); its
footprint then joins the grid. Filling stops when the planner says the box is full. Reported per box and
item size and policy: items packed, the D-grid capacity floor(rows / D) * floor(cols / D), and
compactness = item footprint area / box floor area. Two starts: an empty box, and a box where a
"human" left 3 items at random places (mean over 20 seeds; the 3 count among the items in the box),
which is where goal policies differ.

    python tools/exp_packing.py [--json]

Targets (``docs/strategy.md``), printed with their verdicts, PASS, FAIL or NOT MEASURED, and in ``--json``
as ``targets`` (true, false, null, beside the ``rows``): the paper's scan fills every empty box of
:data:`BOXES` to its D-grid capacity. The exit code is 0 only when every target passes, 1 on a miss or a
target not measured.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from cobot_fill.experiments.verdicts import Verdict, report_verdicts
from cobot_fill.strategy import footprint_cells, plan_placement, subgrid_size
from cobot_fill.strategy.ideal import slide_until_contact

RESOLUTION_M = 0.01
BOXES = (  # (inner length x, inner width y, item diameter) [m]
    (0.30, 0.24, 0.06),
    (0.40, 0.30, 0.06),
    (0.30, 0.24, 0.045),
    (0.36, 0.36, 0.08),
)
POLICIES = {
    "paper (scan)": {},
    "contact": {"goal_policy": "contact"},
    "scan, start 0.16 m": {"start_offset_m": 0.16},
    "contact, start 0.16 m": {"goal_policy": "contact", "start_offset_m": 0.16},
}


def scatter(shape: tuple[int, int], item: float, count: int, rng: np.random.Generator) -> np.ndarray:
    """A grid with ``count`` non-overlapping items at random places."""
    grid = np.zeros(shape)
    placed = 0
    while placed < count:
        center = (rng.uniform(item / 2, shape[1] * RESOLUTION_M - item / 2),
                  rng.uniform(item / 2, shape[0] * RESOLUTION_M - item / 2))
        mask = footprint_cells(shape, RESOLUTION_M, center, item)
        if grid[mask].max() == 0.0:
            grid[mask] = 1.0
            placed += 1
    return grid


def fill(length: float, width: float, item: float, options: dict, *, scattered: int = 0, seed: int = 0) -> dict:
    shape = (round(width / RESOLUTION_M), round(length / RESOLUTION_M))
    grid = scatter(shape, item, scattered, np.random.default_rng(seed))
    items = [None] * scattered
    while (placement := plan_placement(grid, RESOLUTION_M, item, **options)) is not None:
        final = slide_until_contact(grid, RESOLUTION_M, placement.start_xy, placement.direction, item)
        mask = footprint_cells(shape, RESOLUTION_M, final, item)
        if grid[mask].max() >= 0.2:  # cannot happen: the slide only moves through free footprints
            raise RuntimeError("an idealized placement overlapped an item")
        grid[mask] = 1.0
        items.append(final)
        if len(items) > shape[0] * shape[1]:
            raise RuntimeError("runaway filling")
    size = subgrid_size(item, RESOLUTION_M)
    capacity = (shape[0] // size) * (shape[1] // size)
    return {
        "items": len(items),
        "capacity": capacity,
        "compactness": len(items) * math.pi * item**2 / 4 / (length * width),
    }


def measure() -> list[dict]:
    """One row per box, item size and policy: the empty box's :func:`fill` and the means over 20 seeds of the
    box with 3 items scattered first."""
    results = []
    for length, width, item in BOXES:
        for name, options in POLICIES.items():
            empty = fill(length, width, item, options)
            runs = [fill(length, width, item, options, scattered=3, seed=seed) for seed in range(20)]
            results.append({"box_m": [length, width], "item_m": item, "policy": name, **empty,
                            "scattered3_items_mean": float(np.mean([r["items"] for r in runs])),
                            "scattered3_compactness_mean": float(np.mean([r["compactness"] for r in runs]))})
    return results


#: The policy whose empty-box fill is a target.
PAPER = "paper (scan)"


def targets(results: list[dict]) -> dict[str, Verdict]:
    """Per box of :data:`BOXES`: the paper's scan filled the empty box to its D-grid capacity (True PASS,
    False FAIL, None NOT MEASURED: no row)."""
    checks: dict[str, Verdict] = {}
    for length, width, item in BOXES:
        row = next((r for r in results if r["policy"] == PAPER and r["box_m"] == [length, width]
                    and r["item_m"] == item), None)
        checks[f"{PAPER}: the empty {length:.2f}x{width:.2f} m box filled to its D-grid capacity, {item:g} m items"] = (
            None if row is None else row["items"] >= row["capacity"])
    return checks


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    results = measure()
    checks = targets(results)
    if args.json:
        print(json.dumps({"rows": results, "targets": checks}, indent=2))
        return report_verdicts(checks, json_mode=True)
    print("packing with idealized placement (grid 1 cm)")
    print(f"  {'':41}{'empty box':^26}  {'3 items scattered first (20 seeds)':^30}")
    print(f"  {'box [m]':>11} {'item':>6}  {'policy':<22} {'items':>5} {'capacity':>8} {'compactness':>11}"
          f"   {'items (mean)':>12} {'compactness':>12}")
    for r in results:
        box = f"{r['box_m'][0]:.2f}x{r['box_m'][1]:.2f}"
        print(f"  {box:>11} {r['item_m']:6.3f}  {r['policy']:<22} {r['items']:5d} {r['capacity']:8d} "
              f"{r['compactness']:11.3f}   {r['scattered3_items_mean']:12.2f} {r['scattered3_compactness_mean']:12.3f}")
    return report_verdicts(checks, json_mode=False)


if __name__ == "__main__":
    sys.exit(main())
