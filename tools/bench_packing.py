#!/usr/bin/env python3
"""Our placing rules on a published online 3D packing benchmark: setting 1 of Zhao et al., "Learning
Efficient Online 3D Bin Packing on Packing Configuration Trees" (ICLR 2022), without physics.

    python tools/bench_packing.py [--sequences 1000] [--lookahead-sequences 1000] [--workers 2] [--json]

The setting, the stability rule and how our planner meets them: :mod:`cobot_fill.experiments.online_packing`
(a 10 x 10 x 10 bin, the 125 items of sides 1..5, 2 orientations, the centre of mass over the contact's
hull). Each rule packs the same sequences (sequence k drawn with seed k); printed per rule: the mean space
utilisation with its 95 % interval, the items per sequence and the planner's items per second, beside the
published figures (PCT 76.0 %, deepest-bottom-left 60.5 %). Sequences run on Ray with ``--workers`` > 1
(the ``sweep`` extra), else in this process. The table is in ``docs/strategy.md`` ("Rules").

Check, printed with its verdict (PASS, FAIL or NOT MEASURED; in ``--json`` as ``checks``): ``scored`` at
65 % or more, above the published deepest-bottom-left. The exit code is 0 only when it passes.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cobot_fill.experiments.online_packing import PUBLISHED, pack_sequence  # noqa: E402
from cobot_fill.experiments.verdicts import Verdict, report_verdicts  # noqa: E402

#: (name, rule, lookahead)
RULES = (("paper", "paper", 0), ("scored", "scored", 0), ("scored + lookahead 1", "scored", 1))
TARGET = 0.65


def pack_range(rule: str, lookahead: int, seeds: list[int]) -> list[tuple[float, int, float]]:
    """(utilisation, items, planner seconds) of each sequence (seed k: ``numpy.random.default_rng(k)``)."""
    out = []
    for seed in seeds:
        episode = pack_sequence(rule, np.random.default_rng(seed), lookahead=lookahead)
        out.append((episode.utilisation, len(episode.placed), episode.planner_s))
    return out


def run_rule(rule: str, lookahead: int, sequences: int, workers: int) -> list[tuple[float, int, float]]:
    seeds = list(range(sequences))
    if workers <= 1:
        return pack_range(rule, lookahead, seeds)
    from cobot_fill.experiments.sweep import start_ray

    ray = start_ray(workers, None)
    remote = ray.remote(pack_range)
    chunks = [seeds[k::workers * 4] for k in range(workers * 4)]
    results = ray.get([remote.remote(rule, lookahead, chunk) for chunk in chunks if chunk])
    by_seed = {seed: r for chunk, rs in zip([c for c in chunks if c], results, strict=True)
               for seed, r in zip(chunk, rs, strict=True)}
    return [by_seed[s] for s in seeds]


def summary(name: str, rows: list[tuple[float, int, float]], wall_s: float) -> dict:
    u = np.array([r[0] for r in rows])
    items = sum(r[1] for r in rows)
    planner_s = sum(r[2] for r in rows)
    return {"rule": name, "sequences": len(rows), "utilisation": float(u.mean()),
            "ci95": float(1.96 * u.std(ddof=1) / math.sqrt(len(u))) if len(u) > 1 else math.nan,
            "items_per_sequence": items / len(rows), "items_per_s": items / planner_s if planner_s else math.nan,
            "wall_s": wall_s}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequences", type=int, default=1000)
    parser.add_argument("--lookahead-sequences", type=int, default=None, help="default: --sequences")
    parser.add_argument("--workers", type=int, default=1, help="> 1: on Ray")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = []
    for name, rule, lookahead in RULES:
        count = args.sequences if not lookahead else (args.lookahead_sequences or args.sequences)
        if count <= 0:
            continue
        t0 = time.perf_counter()
        rows.append(summary(name, run_rule(rule, lookahead, count, args.workers), time.perf_counter() - t0))
    scored = next((r for r in rows if r["rule"] == "scored"), None)
    measured = None if scored is None else scored["utilisation"] >= TARGET
    checks: dict[str, Verdict] = {f"scored >= {TARGET:.0%} space utilisation in setting 1": measured}
    if args.json:
        print(json.dumps({"rules": rows, "published": PUBLISHED, "checks": checks}, indent=1))
    else:
        print(f"{'rule':>22} {'sequences':>9} {'utilisation':>16} {'items/seq':>9} {'items/s':>8}")
        for r in rows:
            print(f"{r['rule']:>22} {r['sequences']:>9} {r['utilisation']:>9.1%} ± {r['ci95']:.1%} "
                  f"{r['items_per_sequence']:>9.1f} {r['items_per_s']:>8.0f}")
        for name, value in PUBLISHED.items():
            print(f"{name:>22.22} {'':>9} {value:>9.1%}   (published)")
    return report_verdicts(checks, json_mode=args.json)


if __name__ == "__main__":
    sys.exit(main())
