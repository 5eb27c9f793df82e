#!/usr/bin/env python3
"""Benchmark of the items placing strategy (Alg. 1): fast (summed-area tables) vs the reference loops.

Grids: 24 x 36 cells at 1 cm and 240 x 360 cells at 1 mm, 30 % filled at random in two ways: "cells"
(each cell occupied with probability 0.3: no 6 cm square is free, so both implementations scan the
whole grid, the worst case) and "items" (randomly placed 6 cm items until 30 % of the cells are covered:
the scan stops at the first free square).

    python tools/bench_strategy.py [--json] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from cobot_fill.strategy import footprint_cells, plan_placement, plan_placement_reference

ITEM_M = 0.06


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    results = []
    cases = [(shape, resolution, mode, reps) for mode in ("cells", "items")
             for shape, resolution, reps in (((24, 36), 0.01, (500, 50)), ((240, 360), 0.001, (50, 3)))]
    for shape, resolution, mode, (repeats_fast, repeats_ref) in cases:
        if mode == "cells":
            grid = np.where(rng.random(shape) < 0.30, rng.uniform(0.6, 1.0, shape), 0.0)
        else:
            grid = random_fill(shape, resolution, 0.30, rng)
        fast = plan_placement(grid, resolution, ITEM_M)
        reference = plan_placement_reference(grid, resolution, ITEM_M)
        if fast != reference:
            raise SystemExit(f"fast and reference disagree on the {shape} grid: {fast} vs {reference}")
        t_fast = median_time(plan_placement, grid, resolution, ITEM_M, repeats=repeats_fast)
        t_ref = median_time(plan_placement_reference, grid, resolution, ITEM_M, repeats=repeats_ref)
        results.append({
            "grid": f"{shape[0]}x{shape[1]}", "resolution_m": resolution, "fill_mode": mode,
            "fill": float((grid > 0).mean()),
            "goal_cell": None if fast is None else list(fast.goal_cell),
            "fast_median_ms": 1e3 * t_fast, "reference_median_ms": 1e3 * t_ref, "speedup": t_ref / t_fast,
        })
    if args.json:
        print(json.dumps(results, indent=2))
        return
    print("items placing strategy (Alg. 1): median time per call")
    for r in results:
        target = 0.5 if r["resolution_m"] == 0.01 else 20.0
        print(f"  {r['grid']:>8} at {1e3 * r['resolution_m']:>2.0f} mm, {r['fill_mode']:>5} {100 * r['fill']:.0f} %, "
              f"goal {str(r['goal_cell']):>8}:  fast {r['fast_median_ms']:7.3f} ms (target {target:4}) "
              f"  reference {r['reference_median_ms']:9.2f} ms   ratio {r['speedup']:7.1f}")


if __name__ == "__main__":
    main()
