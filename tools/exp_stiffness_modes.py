#!/usr/bin/env python3
"""The paper's Fig. 10 as an experiment: slot insertion with a lateral misalignment (0-15 mm, from the
seed) in each stiffness mode; prints the success rate of each mode and every trial.

    python tools/exp_stiffness_modes.py [--json] [--trials 20] [--first-seed 0]

The setup and the success criterion are in :mod:`cobot_fill.experiments.stiffness_modes`.
"""

from __future__ import annotations

import argparse
import json
import time

from cobot_fill.experiments.stiffness_modes import run_experiment


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--trials", type=int, default=20, help="trials (seeds) per mode (default 20)")
    parser.add_argument("--first-seed", type=int, default=0)
    args = parser.parse_args()
    start = time.perf_counter()
    result = run_experiment(range(args.first_seed, args.first_seed + args.trials))
    result["wall_time_s"] = time.perf_counter() - start
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"slot insertion, misalignment 0-15 mm, {args.trials} trials per mode "
          f"({result['wall_time_s']:.0f} s wall)")
    for mode, rate in result["success_rate"].items():
        print(f"  {mode:>9}: {100 * rate:5.1f} % success")
    print("\n  mode       seed  misalign  success  x offset  gap to wall  slide     travel")
    for t in result["trials"]:
        print(f"  {t['mode']:>9} {t['seed']:5d} {1e3 * t['misalignment_m']:7.1f} mm  {str(t['success']):>6}"
              f" {1e3 * t['final_x_offset_m']:7.1f} mm {1e3 * t['final_gap_to_end_wall_m']:8.1f} mm"
              f"  {t['slide_outcome']:<8} {1e3 * t['slide_travel_m']:5.0f} mm {t['cause']}")


if __name__ == "__main__":
    main()
