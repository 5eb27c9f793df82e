#!/usr/bin/env python3
"""How far the planner alone gets on the streams of ``tools/exp_fill.py``, against the geometric bound: the
greedy reference packer (the task's own rule on a perfectly known grid, no physics) at finer grids than the
robot's 1 cm, passing over the items that fit nowhere (``additions.pass_unfit_items``) or stopping at the
first, one layer.

    python tools/packing_ceiling.py [--seeds 3] [--mixes cartons,mixed,cylinders] [--rule scored]
                                    [--resolutions 0.01,0.005,0.0025] [--json]

The bound (strategy/bound.py) chooses the best subset of the whole stream, knowing every item; the robot
takes them in the belt's order, one at a time, on the grid it perceives. Where this ceiling is below a
target of ``fill_vs_bound``, no execution reaches it with that planner: the shortfall lies in the grid and
the online order, not in the robot. Prints one line per box and seed and the least ratio per mix and
resolution; an experiment, with no target of its own (exit 0).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cobot_fill.config.loader import load_scenario  # noqa: E402
from cobot_fill.task.report import greedy_pack, stream_bounds  # noqa: E402

sys.path.insert(0, str(ROOT / "tools"))
from exp_fill import BOXES, COUNTS, SCENES  # noqa: E402


def ceiling(mix: str, box: tuple[float, float], seed: int, rule: str, resolution: float, passing: bool) -> dict:
    config = load_scenario(SCENES[mix], [f"strategy.rule={rule}", f"scene.box.inner_length_m={box[0]}",
                                         f"scene.box.inner_width_m={box[1]}", f"scene.items.count={COUNTS[mix]}",
                                         f"seed={seed}", f"perception.grid_resolution_m={resolution}",
                                         f"additions.pass_unfit_items={str(passing).lower()}"])
    bound, _ = stream_bounds(config)
    packed = greedy_pack(config).placed
    return {"mix": mix, "box": box, "seed": seed, "resolution_m": resolution, "passing": passing,
            "bound": bound.items, "packed": packed, "ratio": packed / bound.items if bound.items else None}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--mixes", default=",".join(SCENES))
    parser.add_argument("--rule", default="scored", choices=("paper", "scored"))
    parser.add_argument("--resolutions", default="0.01,0.005,0.0025")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    mixes, resolutions = args.mixes.split(","), [float(r) for r in args.resolutions.split(",")]
    if not set(mixes) <= set(SCENES):
        parser.error(f"--mixes from {','.join(SCENES)}")
    rows = [ceiling(mix, box, seed, args.rule, res, passing) for mix in mixes for box in BOXES[mix]
            for seed in range(args.seeds) for res in resolutions for passing in (False, True)]
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    for r in rows:
        print(f"{r['mix']:>9} {r['box'][0]:.3f} x {r['box'][1]:.3f} seed {r['seed']} "
              f"grid {r['resolution_m'] * 1000:.1f} mm {'passing' if r['passing'] else 'stopping'}: "
              f"{r['packed']}/{r['bound']} ({r['ratio']:.2f})")
    print("least ratio over the boxes and seeds:")
    for mix in mixes:
        for res in resolutions:
            for passing in (False, True):
                ratios = [r["ratio"] for r in rows
                          if (r["mix"], r["resolution_m"], r["passing"]) == (mix, res, passing)]
                mean = sum(ratios) / len(ratios)
                print(f"  {mix:>9}, grid {res * 1000:.1f} mm, {'passing' if passing else 'stopping'}: "
                      f"least {min(ratios):.2f}, mean {mean:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
