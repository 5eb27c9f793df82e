#!/usr/bin/env python3
"""Per-frame cost of the perception pipeline on 640 x 480 frames (medians over a few scenes).

    python tools/bench_perception.py [--json] [--frames 20]

Render (RGB + depth, MuJoCo on EGL), deprojection of a whole frame, ArUco, box detection, occupancy-grid
update (per frame), item detection. Targets, render excluded: grid update <= 5 ms, box detection
<= 20 ms, ArUco <= 5 ms, item detection <= 10 ms.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from cobot_fill.experiments import perception_eval as ev


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--frames", type=int, default=20)
    args = parser.parse_args()
    _, world, perception, _, _ = ev.arranged_box_world(0, count=10)
    ev.frames_over_time(world, 1)  # the first render creates the GL context: not timed
    times: dict[str, list[float]] = {k: [] for k in ("render", "deproject", "aruco", "box", "grid", "items")}
    clock = time.perf_counter
    ticks = int(round(world.camera.period_s / world.timestep_s))
    for _ in range(args.frames):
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
    result = {f"{k}_median_ms": float(np.median(v)) for k, v in times.items()}
    result["frames"] = args.frames
    if args.json:
        print(json.dumps(result, indent=2))
        return
    targets = {"aruco": 5, "box": 20, "grid": 5, "items": 10}
    print(f"perception cost per 640 x 480 frame (median of {args.frames})")
    for key in times:
        target = f"(target {targets[key]} ms)" if key in targets else ""
        print(f"  {key:>10}  {result[f'{key}_median_ms']:7.2f} ms  {target}")


if __name__ == "__main__":
    main()
