#!/usr/bin/env python3
"""Whole-run cost and outcome of the autonomous scenario, then of the default box at random poses.

    python tools/bench_scenario.py [--json] [--seeds 5] [--scenario scenes/autonomous.toml]

First the scenario as configured: wall time, sim time, real-time factor, and the share of wall time in
physics (mj_step), control (state -> torque at 1 kHz), rendering (frames and their noise), perception,
strategy and the rest (motions, FSM, gripper, bookkeeping). Target: whole-run real-time factor >= 5.
Then ``--seeds`` more runs with the box at a random pose (seeds 0..N-1, the tests' ranges): fill ratio,
items inside and upright, failures, and whether each meets the acceptance (>= 95 % of capacity, every
item inside and upright, no torque limit reached, no failure left unrecovered).
"""

from __future__ import annotations

import argparse
import json

from cobot_fill.config import load_scenario
from cobot_fill.experiments.scenario_runs import run_scenario, with_random_box_pose
from cobot_fill.paths import scenes_dir


def summary(outcome) -> dict:
    r = outcome.report
    return {"seed": r["seed"], "box_pose": [r["config"]["scene"]["box"][k] for k in ("center_x_m", "center_y_m",
                                                                                    "yaw_rad")],
            "items_placed": r["items_placed_robot"], "capacity": r["capacity"], "fill_ratio": r["fill_ratio"],
            "inside_and_upright": outcome.all_placed_inside_and_upright, "failures": r["failures"],
            "end_reason": r["end_reason"], "acceptable": outcome.acceptable(), "sim_time_s": r["sim_time_s"],
            "wall_time_s": r["wall_time_s"], "real_time_factor": r["real_time_factor"],
            "cycle_time_mean_s": r["cycle_time_s"]["mean"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--seeds", type=int, default=5, help="random box poses to run after the scenario")
    parser.add_argument("--scenario", default=str(scenes_dir() / "autonomous.toml"))
    args = parser.parse_args()
    config = load_scenario(args.scenario)
    main_run = run_scenario(config)
    r = main_run.report
    split = r["wall_time_split_s"]
    result = {"scenario": summary(main_run),
              "wall_time_share": {k: v / r["wall_time_s"] for k, v in split.items()},
              "wall_time_split_s": split,
              "ticks": round(r["sim_time_s"] * 1000), "camera_renders": r["camera_renders"],
              "random_poses": []}
    for seed in range(args.seeds):
        result["random_poses"].append(summary(run_scenario(with_random_box_pose(config, seed))))
        if not args.json:
            s = result["random_poses"][-1]
            print(f"  seed {seed}: {s['items_placed']}/{s['capacity']} fill {s['fill_ratio']:.2f} "
                  f"inside+upright {s['inside_and_upright']} failures {s['failures']} -> "
                  f"{'ok' if s['acceptable'] else 'NOT ACCEPTABLE'} (RTF {s['real_time_factor']:.1f})", flush=True)
    poses = result["random_poses"]
    result["random_poses_acceptable"] = sum(p["acceptable"] for p in poses)
    if args.json:
        print(json.dumps(result, indent=2))
        return
    s = result["scenario"]
    print(f"{config.name}: {s['items_placed']}/{s['capacity']} items, fill {s['fill_ratio']:.2f}, "
          f"failures {s['failures']}, end: {s['end_reason']}")
    print(f"  sim {s['sim_time_s']:.1f} s in {s['wall_time_s']:.1f} s wall: real-time factor "
          f"{s['real_time_factor']:.2f} (target >= 5); cycle {s['cycle_time_mean_s']:.1f} s per item; "
          f"{result['camera_renders']} renders")
    print("  wall time share: " + ", ".join(f"{k} {v:.1%}" for k, v in result["wall_time_share"].items()))
    if poses:
        print(f"  random box poses: {result['random_poses_acceptable']}/{len(poses)} acceptable")


if __name__ == "__main__":
    main()
