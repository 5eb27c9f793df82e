#!/usr/bin/env python3
"""What each of our additions to the paper's method buys: the default box filled by the paper's pipeline
(``scenes/paper.toml``), by ours (``scenes/autonomous.toml``, every addition on), and by ours minus each
addition in turn, over several seeds.

    python tools/exp_ablation.py [--seeds 5] [--poses random|default] [--variants paper,ours,-seat] [--json]
                                 [--cache DIR]

A seed k puts the default box (0.305 x 0.245 m, 20 items of 6 cm) at the random pose k of the benchmarks
(centre x 0.42-0.60 m, y 0-0.15 m, any yaw) and seeds the run (perception noise, the cell) with k;
``--poses default`` keeps the box where the scenario has it and varies only the seed. Per variant: fill
(items in the box / capacity), placement success (placements that settled within
``task.placement_tolerance_m`` of their goal, upright, after a slide that met contact), items the robot
placed, cycle time, in how many runs the impedance law stayed within the torque and torque-rate limits,
how the runs ended and the failures by cause, summed over the seeds. Runs are
sequential, one process; ``--cache DIR`` keeps each run's report there and reuses it.

``additions.reorganize_others_as_obstacles`` acts only when reorganizing (Alg. 2): in this filling
experiment it changes nothing, so it has no row here.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cobot_fill.config import ScenarioConfig, load_scenario  # noqa: E402
from cobot_fill.experiments.scenario_runs import run_scenario, with_random_box_pose  # noqa: E402
from cobot_fill.paths import scenes_dir  # noqa: E402
from cobot_fill.task.report import RunReport  # noqa: E402

FILL_ONLY = ("reorganize_others_as_obstacles",)


def variants() -> dict[str, ScenarioConfig]:
    """name -> config of every variant, in the table's order."""
    ours = load_scenario(scenes_dir() / "autonomous.toml")
    out = {"paper": load_scenario(scenes_dir() / "paper.toml"), "ours": ours}
    for name in ours.additions.names():
        if name not in FILL_ONLY:
            out[f"-{name}"] = load_scenario(scenes_dir() / "autonomous.toml", [f"additions.{name}=false"])
    return out


def run_one(config: ScenarioConfig, seed: int, poses: str, max_sim_s: float, cache: Path | None,
            name: str) -> RunReport:
    path = None if cache is None else cache / f"{name}-{poses}-{seed}.json"
    if path is not None and path.exists():
        return RunReport.model_validate_json(path.read_text())
    if poses == "random":
        config = with_random_box_pose(config, seed)
    else:
        config = config.model_copy(update={"seed": seed})
    report = run_scenario(config, max_sim_s=max_sim_s).report
    if path is not None:
        path.write_text(report.model_dump_json())
    return report


def summarize(reports: list[RunReport]) -> dict:
    def spread(values):
        values = [v for v in values if v is not None]
        if not values:
            return {"mean": None, "std": None}
        return {"mean": statistics.fmean(values), "std": statistics.pstdev(values) if len(values) > 1 else 0.0}

    failures, ends = Counter(), Counter()
    for r in reports:
        failures.update(r.failures)
        failures.update({f"placement: {k}": v for k, v in r.placement_failures.items()})
        ends[r.end_reason] += 1
    return {"runs": len(reports), "fill": spread([r.fill_ratio for r in reports]),
            "placement_success": spread([r.placement_success_ratio for r in reports]),
            "items_placed_robot": spread([r.items_placed_robot for r in reports]),
            "cycle_time_s": spread([r.cycle_time_s.mean for r in reports]),
            "failures": dict(failures.most_common()), "end_reasons": dict(ends.most_common()),
            "runs_within_torque_limits": sum(r.torque_demand.within_limits for r in reports)}


def _pm(stat: dict, fmt: str) -> str:
    return "—" if stat["mean"] is None else f"{stat['mean']:{fmt}} ± {stat['std']:{fmt}}"


def table(results: dict[str, dict]) -> str:
    lines = ["| variant | fill | placement success | placed | cycle time [s] | law within the torque limits | ended "
             "| failures (sum over seeds) |",
             "|---|---|---|---|---|---|---|---|"]
    for name, s in results.items():
        ends = ", ".join(f"{k} ×{v}" for k, v in s["end_reasons"].items())
        failures = ", ".join(f"{k} ×{v}" for k, v in s["failures"].items()) or "none"
        lines.append(f"| {name} | {_pm(s['fill'], '.3f')} | {_pm(s['placement_success'], '.3f')} | "
                     f"{_pm(s['items_placed_robot'], '.1f')} | {_pm(s['cycle_time_s'], '.1f')} | "
                     f"{s['runs_within_torque_limits']}/{s['runs']} runs | {ends} | {failures} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 per variant (default 5)")
    parser.add_argument("--poses", choices=("random", "default"), default="random",
                        help="the box at seed k's random pose (default) or where the scenario has it")
    parser.add_argument("--variants", default=None,
                        help="comma-separated subset, e.g. paper,ours,-seat (default: all)")
    parser.add_argument("--max-sim-s", type=float, default=1800.0, help="sim time limit per run [s]")
    parser.add_argument("--cache", type=Path, default=None, help="keep each run's report in this folder, reuse it")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error("--seeds must be at least 1")
    configs = variants()
    chosen = list(configs) if args.variants is None else [v.strip() for v in args.variants.split(",") if v.strip()]
    unknown = [v for v in chosen if v not in configs]
    if unknown:
        parser.error(f"unknown variants {unknown}; choose from {list(configs)}")
    if args.cache is not None:
        args.cache.mkdir(parents=True, exist_ok=True)
    results, start = {}, time.perf_counter()
    for name in chosen:
        reports = []
        for seed in range(args.seeds):
            report = run_one(configs[name], seed, args.poses, args.max_sim_s, args.cache, name)
            reports.append(report)
            print(f"{name:>26} seed {seed}: fill {report.fill_ratio:.2f}, placements "
                  f"{report.placement_success}/{len(report.placements)}, {report.end_reason} "
                  f"({time.perf_counter() - start:.0f} s)", file=sys.stderr, flush=True)
        results[name] = summarize(reports)
    if args.json:
        print(json.dumps({"seeds": args.seeds, "poses": args.poses, "variants": results}, indent=2))
    else:
        print(f"The default box, {args.seeds} seeds ({args.poses} poses), mean ± std over the seeds:\n")
        print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
