#!/usr/bin/env python3
"""The paper's Fig. 10 comparison at scale: slot insertion (``cobot_fill.experiments.stiffness_modes``:
an item slid into a slot 5 mm wider than itself, with a lateral misalignment of 0-15 mm drawn from the
seed) in each stiffness mode, adaptive (the eq. 8 ellipsoid: k_high along u, k_low across), stiff (k_high
everywhere) and compliant (k_low everywhere), for k_low in {100, 200, 400} N/m.

    python tools/exp_gains.py [--seeds 20] [--workers 2] [--out runs/gains] [--json]

Built on the sweep's engine (``cobot_fill.experiments.sweep.run_specs``, Ray): one run a trial,
resumable in ``--out``. The stiff mode does not use k_low: it runs once. Per variant: insertions that
succeeded (the item's centre within 5 mm of the slot's centre line and touching the end wall), the mean
final lateral offset and gap to the end wall, and how the slides ended.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cobot_fill.experiments.stiffness_modes import trial_summary  # noqa: E402
from cobot_fill.experiments.sweep import ResultStore, RunSpec, run_specs  # noqa: E402

K_LOWS = (100, 200, 400)


def variants() -> list[tuple[tuple[str, str], ...]]:
    out = []
    for mode in ("adaptive", "compliant"):
        out += [(("controller.stiffness_mode", mode), ("controller.k_low_n_per_m", f"{k:.1f}")) for k in K_LOWS]
    out.append((("controller.stiffness_mode", "stiff"),))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=20, help="trials (seeds 0..N-1) per variant (default 20)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--address", default=None, help="an existing Ray cluster")
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "gains")
    parser.add_argument("--quiet", action="store_true")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    specs = [RunSpec(v, seed) for seed in range(args.seeds) for v in variants()]
    records = run_specs(specs, ResultStore(args.out / "runs.jsonl"), fn=trial_summary, args=(),
                        workers=args.workers, address=args.address, quiet=args.quiet)
    rows = []
    for variant in variants():
        done = [r.summary for r in records if tuple(r.variant.items()) == variant and r.ok]
        failed = sum(1 for r in records if tuple(r.variant.items()) == variant and not r.ok)
        values = dict(variant)
        rows.append({"mode": values["controller.stiffness_mode"],
                     "k_low_n_per_m": float(values.get("controller.k_low_n_per_m", "nan")),
                     "trials": len(done), "failed_runs": failed,
                     "success": sum(t["success"] for t in done) / len(done) if done else None,
                     "mean_abs_offset_mm": statistics.fmean(abs(t["final_x_offset_m"]) * 1e3 for t in done),
                     "mean_gap_mm": statistics.fmean(t["final_gap_to_end_wall_m"] * 1e3 for t in done),
                     "slides": dict(Counter(t["slide_outcome"] for t in done))})
    if args.json:
        print(json.dumps({"seeds": args.seeds, "variants": rows}, indent=2))
        return 0
    print(f"Slot insertion, misalignment 0-15 mm, {args.seeds} trials per variant:\n")
    print("| mode | k_low [N/m] | trials | success | mean abs. offset [mm] | mean gap to wall [mm] | slides |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        k = "—" if r["k_low_n_per_m"] != r["k_low_n_per_m"] else f"{r['k_low_n_per_m']:.0f}"
        slides = ", ".join(f"{k2} x{v}" for k2, v in r["slides"].items())
        print(f"| {r['mode']} | {k} | {r['trials']} | {r['success']:.2f} | {r['mean_abs_offset_mm']:.1f} | "
              f"{r['mean_gap_mm']:.1f} | {slides} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
