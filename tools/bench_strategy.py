#!/usr/bin/env python3
"""Benchmark of the items placing strategy (Alg. 1): fast (summed-area tables) vs the reference loops.

Grids: 24 x 36 cells at 1 cm and 240 x 360 cells at 1 mm, 30 % filled at random in two ways: "cells"
(each cell occupied with probability 0.3: no 6 cm square is free, so both implementations scan the
whole grid, the worst case) and "items" (randomly placed 6 cm items until 30 % of the cells are covered:
the scan stops at the first free square).

    python tools/bench_strategy.py [--json] [--seed 0]

Targets (printed with their verdicts, PASS, FAIL or NOT MEASURED, and in ``--json`` as ``targets``: true,
false, null, beside the ``cases``): the fast planner's median <= 0.5 ms per call on 24 x 36 cells at 1 cm
and <= 20 ms on 240 x 360 at 1 mm, in both fills, and the same placement as the reference on every grid.
The exit code is 0 only when every target passes, 1 on a miss or a target not measured.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from cobot_fill.experiments.verdicts import Verdict, at_most, every, report_verdicts
from cobot_fill.strategy import footprint_cells, plan_placement, plan_placement_reference

ITEM_M = 0.06
#: The fast planner's median time targets per call [ms], by grid resolution [m].
TARGETS_MS = {0.01: 0.5, 0.001: 20.0}
#: (grid shape, resolution [m], repeats of the fast and of the reference planner) of each case.
GRIDS = (((24, 36), 0.01, (500, 50)), ((240, 360), 0.001, (50, 3)))
FILL_MODES = ("cells", "items")


def random_fill(shape: tuple[int, int], resolution: float, fraction: float, rng: np.random.Generator) -> np.ndarray:
    """A grid with non-overlapping 6 cm discs at random places until ``fraction`` of it is covered."""
    grid = np.zeros(shape)
    height, width = shape[0] * resolution, shape[1] * resolution
    for _ in range(10_000):
        if (grid > 0).mean() >= fraction:
            break
        center = (rng.uniform(ITEM_M / 2, width - ITEM_M / 2), rng.uniform(ITEM_M / 2, height - ITEM_M / 2))
        mask = footprint_cells(shape, resolution, center, ITEM_M)
        if grid[mask].max() == 0.0:
            grid[mask] = rng.uniform(0.6, 1.0)
    return grid


def median_time(function, *args, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function(*args)
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def measure(seed: int) -> list[dict]:
    """Each case's fill, the planners' median time per call [ms] and whether they agree (fill modes x
    :data:`GRIDS`)."""
    rng = np.random.default_rng(seed)
    results = []
    cases = [(shape, resolution, mode, reps) for mode in FILL_MODES for shape, resolution, reps in GRIDS]
    for shape, resolution, mode, (repeats_fast, repeats_ref) in cases:
        if mode == "cells":
            grid = np.where(rng.random(shape) < 0.30, rng.uniform(0.6, 1.0, shape), 0.0)
        else:
            grid = random_fill(shape, resolution, 0.30, rng)
        fast = plan_placement(grid, resolution, ITEM_M)
        reference = plan_placement_reference(grid, resolution, ITEM_M)
        t_fast = median_time(plan_placement, grid, resolution, ITEM_M, repeats=repeats_fast)
        t_ref = median_time(plan_placement_reference, grid, resolution, ITEM_M, repeats=repeats_ref)
        results.append({
            "grid": f"{shape[0]}x{shape[1]}", "resolution_m": resolution, "fill_mode": mode,
            "fill": float((grid > 0).mean()),
            "goal_cell": None if fast is None else list(fast.goal_cell),
            "reference_goal_cell": None if reference is None else list(reference.goal_cell),
            "agree": fast == reference,
            "fast_median_ms": 1e3 * t_fast, "reference_median_ms": 1e3 * t_ref, "speedup": t_ref / t_fast,
        })
    return results


def targets(results: list[dict]) -> dict[str, Verdict]:
    """The fast planner's time per case against :data:`TARGETS_MS` and its agreement with the reference: True
    PASS, False FAIL, None NOT MEASURED (a case missing)."""
    checks: dict[str, Verdict] = {}
    for mode in FILL_MODES:
        for shape, resolution, _ in GRIDS:
            grid = f"{shape[0]}x{shape[1]}"
            case = next((r for r in results if r["grid"] == grid and r["fill_mode"] == mode), None)
            limit = TARGETS_MS[resolution]
            checks[f"fast on {grid} at {1e3 * resolution:g} mm, {mode}: median <= {limit:g} ms"] = (
                None if case is None else at_most(case["fast_median_ms"], limit))
    checks["fast and reference give the same placement on every grid"] = every(
        [bool(r["agree"]) for r in results] + [None] * (len(FILL_MODES) * len(GRIDS) - len(results)))
    return checks


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    results = measure(args.seed)
    checks = targets(results)
    if args.json:
        print(json.dumps({"cases": results, "targets": checks}, indent=2))
        return report_verdicts(checks, json_mode=True)
    print("items placing strategy (Alg. 1): median time per call")
    for r in results:
        target = TARGETS_MS[r["resolution_m"]]
        disagree = "" if r["agree"] else f"  DISAGREE: reference goal {r['reference_goal_cell']}"
        print(f"  {r['grid']:>8} at {1e3 * r['resolution_m']:>2.0f} mm, {r['fill_mode']:>5} {100 * r['fill']:.0f} %, "
              f"goal {str(r['goal_cell']):>8}:  fast {r['fast_median_ms']:7.3f} ms (target {target:4}) "
              f"  reference {r['reference_median_ms']:9.2f} ms   ratio {r['speedup']:7.1f}{disagree}")
    return report_verdicts(checks, json_mode=False)


if __name__ == "__main__":
    sys.exit(main())
