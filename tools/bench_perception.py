#!/usr/bin/env python3
"""Per-frame cost of the perception pipeline on 640 x 480 frames (medians over a few scenes).

    python tools/bench_perception.py [--json] [--frames 20]

Render (RGB + depth, MuJoCo on EGL), deprojection of a whole frame, ArUco, box detection, occupancy-grid
update (per frame), item detection. Targets, render excluded: grid update <= 5 ms, box detection
<= 20 ms, ArUco <= 5 ms, item detection <= 10 ms (medians), each printed with its verdict, PASS, FAIL or
NOT MEASURED (no frame timed: ``--frames 0``), and in ``--json`` as ``targets`` (true, false, null). The
exit code is 0 only when every target passes, 1 on a miss or a target not measured.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from cobot_fill.experiments import perception_eval as ev
from cobot_fill.experiments.verdicts import Verdict, at_most, report_verdicts

#: Median cost targets per stage [ms] (rendering has none).
TARGETS_MS = {"aruco": 5.0, "box": 20.0, "grid": 5.0, "items": 10.0}
STAGES = ("render", "deproject", "aruco", "box", "grid", "items")


def measure(frames: int) -> dict:
    """The median cost of each stage over ``frames`` frames [ms] (``<stage>_median_ms``; None: no frame)."""
    _, world, perception, _, _ = ev.arranged_box_world(0, count=10)
    ev.frames_over_time(world, 1)  # the first render creates the GL context: not timed
    times: dict[str, list[float]] = {k: [] for k in STAGES}
    clock = time.perf_counter
    ticks = int(round(world.camera.period_s / world.timestep_s))
    for _ in range(frames):
        world.step(ticks)
        t0 = clock()
        frame = world.camera.capture()
        t1 = clock()
        frame.camera.deproject(frame.depth)
        t2 = clock()
        perception.locate_conveyor(frame)
        t3 = clock()
        box = perception.detect_box(frame)
        t4 = clock()
        perception.update_grid([frame], box)
        t5 = clock()
        perception.detect_items(frame, box)
        t6 = clock()
        for key, dt in zip(times, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5), strict=True):
            times[key].append(1e3 * dt)
    result: dict = {f"{k}_median_ms": float(np.median(v)) if v else None for k, v in times.items()}
    result["frames"] = frames
    return result


def targets(result: dict) -> dict[str, Verdict]:
    """Each stage's median against :data:`TARGETS_MS`: True PASS, False FAIL, None NOT MEASURED."""
    return {f"{key}: median <= {limit:g} ms": at_most(result.get(f"{key}_median_ms"), limit)
            for key, limit in TARGETS_MS.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--frames", type=int, default=20)
    args = parser.parse_args(argv)
    result = measure(args.frames)
    result["targets"] = targets(result)
    if args.json:
        print(json.dumps(result, indent=2))
        return report_verdicts(result["targets"], json_mode=True)
    print(f"perception cost per 640 x 480 frame (median of {args.frames})")
    for key in STAGES:
        value = result[f"{key}_median_ms"]
        target = f"(target {TARGETS_MS[key]:g} ms)" if key in TARGETS_MS else ""
        print(f"  {key:>10}  {'n/a' if value is None else f'{value:7.2f}'} ms  {target}")
    return report_verdicts(result["targets"], json_mode=False)


if __name__ == "__main__":
    sys.exit(main())
