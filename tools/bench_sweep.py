#!/usr/bin/env python3
"""How well a sweep uses the machine: the same 8 runs with 1 worker, then with 2 (or ``--workers``).

    python tools/bench_sweep.py [--runs 8] [--workers 1,2] [--items 2] [--json]

The runs: ``scenes/autonomous.toml`` with ``--items`` items (the run ends when they are placed), seeds
0..runs-1, so every run does the same work (same box, same items; the seed changes only the camera's
noise). Each pass starts its own local Ray with that many CPUs in a fresh folder and is timed from
``ray.init`` to the last record written. Prints each pass's wall time, the mean run time inside the
workers, and the ratio of the last pass's wall time to the first's; then the acceptance with its verdict,
PASS, FAIL or NOT MEASURED (in ``--json`` as ``targets``: true, false, null): 2 workers within 0.6x of 1
worker's wall time. It is NOT MEASURED when ``--workers`` leaves out 1 or 2. The exit code is 0 only when
it passes, 1 on a miss, when it was not measured, or when a run failed (the bench stops there).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cobot_fill.experiments.sweep import ResultStore, import_ray, plan_runs, run_scenario_summary, run_specs  # noqa: E402,E501
from cobot_fill.experiments.verdicts import Verdict, at_most, report_verdicts  # noqa: E402

#: The acceptance: the wall time with 2 workers at most this fraction of the wall time with 1.
MAX_RATIO_2_TO_1 = 0.6


def one_pass(workers: int, runs: int, items: int) -> dict:
    ray = import_ray()
    base = [f"scene.items.count={items}", f"task.max_items={items}"]
    specs = plan_runs([], range(runs))
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, logging_level="ERROR")
        try:
            records = run_specs(specs, ResultStore(Path(folder) / "runs.jsonl"), fn=run_scenario_summary,
                                args=(str(ROOT / "scenes" / "autonomous.toml"), 3600.0), base_overrides=base,
                                workers=workers, quiet=True)
            wall = time.perf_counter() - start
        finally:
            ray.shutdown()
    failed = [r.error for r in records if not r.ok]
    if failed:
        raise SystemExit(f"bench_sweep: {len(failed)} runs failed: {failed[0]}")
    return {"workers": workers, "runs": runs, "wall_s": wall,
            "run_wall_s_mean": statistics.fmean(r.wall_s for r in records),
            "run_wall_s_max": max(r.wall_s for r in records),
            "placements": sum(r.summary["placements"] for r in records)}


def targets(passes: list[dict]) -> dict[str, Verdict]:
    """The acceptance over the passes: True PASS, False FAIL, None NOT MEASURED (no pass with 1 or with 2
    workers)."""
    walls = {p["workers"]: p["wall_s"] for p in passes}
    ratio = walls[2] / walls[1] if 1 in walls and 2 in walls else None
    return {f"wall time with 2 workers <= {MAX_RATIO_2_TO_1:g} x with 1": at_most(ratio, MAX_RATIO_2_TO_1)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--workers", default="1,2", help="worker counts to time, comma-separated (default 1,2)")
    parser.add_argument("--items", type=int, default=2, help="items per run (default 2)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    counts = [int(w) for w in args.workers.split(",")]
    passes = [one_pass(w, args.runs, args.items) for w in counts]
    ratio = passes[-1]["wall_s"] / passes[0]["wall_s"]
    checks = targets(passes)
    if args.json:
        print(json.dumps({"passes": passes, "wall_ratio_last_to_first": ratio, "targets": checks}, indent=2))
        return report_verdicts(checks, json_mode=True)
    for p in passes:
        print(f"{p['workers']} worker(s): {p['runs']} runs in {p['wall_s']:.1f} s wall "
              f"(a run {p['run_wall_s_mean']:.1f} s on average in its worker, {p['run_wall_s_max']:.1f} s at most)")
    print(f"wall time with {counts[-1]} workers / with {counts[0]}: {ratio:.2f}")
    return report_verdicts(checks, json_mode=False)


if __name__ == "__main__":
    sys.exit(main())
