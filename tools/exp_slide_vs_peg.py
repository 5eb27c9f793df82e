#!/usr/bin/env python3
"""The paper's central claim, measured: placing at a free start and sliding along u with the self-tuning
stiffness copes with perception error better than placing straight at the goal (peg-in-hole).

    python tools/exp_slide_vs_peg.py [--seeds 20] [--workers 2] [--out runs/slide_vs_peg] [--json]
                                     [--offsets] [--figure docs/slide_vs_peg.png]

Built on ``cobot-fill sweep`` (``cobot_fill.experiments.sweep``, Ray): one sweep over strategy x box pose
error x seed, resumable in ``--out``. The cell: ``scenes/autonomous.toml`` with 6 items into the default
box (0.305 x 0.245 m, 6 cm cylinders: the first row along a wall and one item of the next), the run ending
when they are placed. Strategies:

- ``ours``: place-and-slide with every addition (``docs/additions.md``);
- ``paper``: place-and-slide exactly as the paper has it (every addition off, as ``scenes/paper.toml``);
- ``peg``: peg-in-hole, ``strategy.method = "peg_in_hole"``: lowered straight down at the goal with the
  same contact detection (3 N over the bias), let go where it stopped.

The error: ``perception.error.box_xy_std_m`` = sigma in {0, 2, 4, 6, 8, 12} mm along each of x and y, and
``box_yaw_std_rad`` = sigma / 0.4 m, drawn once per iteration (the box as the robot believes it to be;
the grid is fused in the box as measured, ``docs/perception.md``). ``task.static_timeout_s`` = 10 s: an
item jammed on a wall's rim sticks out of the box, the scene never reads static, and the run ends
10 s later instead of 60 s.

Per strategy and sigma: placement success pooled over all placements of the seeds (settled within
``task.placement_tolerance_m`` of the goal, upright, on the floor, after a slide that met its contact;
for peg-in-hole, after a put-down that reached the floor) with its Wilson 95 % interval, jams per
placement, peak place force, fill, cycle time; and the first placement's success alone (the corner: two
walls, no neighbour, so no grid quantization against a neighbour's edge), from the runs that recorded
each placement's outcome. The crossover: the sigma at which the success falls below 90 % (linear between
the measured points; 0 when it is below at no error). ``--offsets`` adds the start-offset study (the paper's
subjects started 0.05 m from the goal with eyes open, 0.16 m blindfolded): ours with
``strategy.start_offset_m`` in {0.10, 0.16} m at sigma 4 and 12 mm, ``--offset-seeds`` seeds each, beside
the default (one item, 0.06 m) from the main runs.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cobot_fill.config import load_scenario  # noqa: E402
from cobot_fill.experiments.runs import pooled_placements  # noqa: E402
from cobot_fill.experiments.sweep import RunRecord, summarize, sweep, write_summary_csv  # noqa: E402

SIGMAS_MM = (0, 2, 4, 6, 8, 12)
YAW_LEVER_M = 0.4
STRATEGIES = ("ours", "paper", "peg")
OFFSETS_M = (0.10, 0.16)  # and the default, one item (0.06 m), from the main runs
OFFSET_SIGMAS_MM = (4, 12)
BASE = ["scene.items.count=6", "task.max_items=6", "task.static_timeout_s=10.0"]


def paper_additions() -> list[tuple[str, str]]:
    names = load_scenario(ROOT / "scenes" / "autonomous.toml").additions.names()
    return [(f"additions.{name}", "false") for name in names]


def strategy_pairs(strategy: str) -> list[tuple[str, str]]:
    if strategy == "ours":
        return [("strategy.method", "place_and_slide")]
    if strategy == "paper":
        return [("strategy.method", "place_and_slide"), *paper_additions()]
    return [("strategy.method", "peg_in_hole")]


def error_pairs(sigma_mm: float) -> list[tuple[str, str]]:
    sigma = sigma_mm / 1000.0
    return [("perception.error.box_xy_std_m", f"{sigma:.4f}"),
            ("perception.error.box_yaw_std_rad", f"{sigma / YAW_LEVER_M:.5f}")]


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    if n == 0:
        return (math.nan, math.nan)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (centre - half, centre + half)


def point(records: list[RunRecord]) -> dict:
    done = [r.summary for r in records if r.ok and r.summary]
    succeeded, placements = pooled_placements(done)
    jams = sum(s["jams"] for s in done)

    def mean(key):
        values = [s[key] for s in done if s.get(key) is not None]
        return sum(values) / len(values) if values else None

    low, high = wilson(succeeded, placements)
    firsts = [s["placement_outcomes"][0] is None for s in done if s.get("placement_outcomes")]
    first_low, first_high = wilson(sum(firsts), len(firsts))
    return {"runs": len(records), "failed_runs": len(records) - len(done), "placements": placements,
            "success": succeeded / placements if placements else None, "success_ci95": [low, high],
            "first_runs": len(firsts), "first_success": sum(firsts) / len(firsts) if firsts else None,
            "first_success_ci95": [first_low, first_high],
            "jams_per_placement": jams / placements if placements else None, "fill": mean("fill_ratio"),
            "peak_force_n": mean("peak_place_force_n"), "cycle_time_s": mean("cycle_time_mean_s")}


def crossover(sigmas, successes, level=0.9) -> float | None:
    """The first sigma at which success falls below ``level`` (linear between points); None: never."""
    for k, (sigma, value) in enumerate(zip(sigmas, successes, strict=True)):
        if value is not None and value < level:
            if k == 0:
                return float(sigma)
            s0, v0 = sigmas[k - 1], successes[k - 1]
            return float(s0 + (v0 - level) / (v0 - value) * (sigma - s0))
    return None


def figure(results: dict, path: Path, seeds: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.0), dpi=130, sharey=True)
    labels = {"ours": "place-and-slide, ours", "paper": "place-and-slide, the paper's pipeline",
              "peg": "peg-in-hole (start = goal)"}
    panels = (("success", f"every placement (6 items into the default box, {seeds} seeds per point)"),
              ("first_success", "the first placement only: the corner, walls and no neighbour"))
    for ax, (key, title) in zip(axes, panels, strict=True):
        for k, (strategy, marker) in enumerate(zip(STRATEGIES, "osD", strict=True)):
            rows = [r for r in results[strategy] if r[key] is not None]
            xs = [r["sigma_mm"] + 0.15 * (k - 1) for r in rows]
            ys = [r[key] for r in rows]
            err = [[y - r[f"{key}_ci95"][0] for y, r in zip(ys, rows, strict=True)],
                   [r[f"{key}_ci95"][1] - y for y, r in zip(ys, rows, strict=True)]]
            ax.errorbar(xs, ys, yerr=err, marker=marker, capsize=3, label=labels[strategy])
        ax.axhline(0.9, color="grey", lw=0.8, ls="--")
        ax.set_xlabel("box pose error sigma [mm] (per axis; yaw sigma / 0.4 m)")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("placement success (Wilson 95 % interval)")
    axes[0].set_ylim(-0.02, 1.02)
    axes[0].legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _f(value, fmt: str) -> str:
    return "—" if value is None else format(value, fmt)


def table(results: dict) -> str:
    lines = ["| strategy | sigma [mm] | runs | placements | success (95 % CI) | first placement (runs) | "
             "jams / placement | fill | peak force [N] | cycle [s] |", "|---|---|---|---|---|---|---|---|---|---|"]
    for strategy, rows in results.items():
        for r in rows:
            lines.append(f"| {strategy} | {r['sigma_mm']:g} | {r['runs']} | {r['placements']} | "
                         f"{_f(r['success'], '.2f')} ({r['success_ci95'][0]:.2f}-{r['success_ci95'][1]:.2f}) | "
                         f"{_f(r['first_success'], '.2f')} ({r['first_runs']}) | "
                         f"{_f(r['jams_per_placement'], '.2f')} | {_f(r['fill'], '.2f')} | "
                         f"{_f(r['peak_force_n'], '.1f')} | {_f(r['cycle_time_s'], '.1f')} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=20, help="seeds 0..N-1 per point (default 20)")
    parser.add_argument("--workers", type=int, default=2, help="runs at a time (default 2)")
    parser.add_argument("--address", default=None, help="an existing Ray cluster")
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "slide_vs_peg", help="the sweep's folder")
    parser.add_argument("--figure", type=Path, default=None, help="write the figure here (e.g. docs/slide_vs_peg.png)")
    parser.add_argument("--offsets", action="store_true", help="also the start-offset study")
    parser.add_argument("--offset-seeds", type=int, default=10, help="seeds per start-offset point (default 10)")
    parser.add_argument("--strategies", default=",".join(STRATEGIES), help="a subset, e.g. ours,peg")
    parser.add_argument("--quiet", action="store_true")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    args = parser.parse_args(argv)
    strategies = [s for s in args.strategies.split(",") if s]
    if args.seeds < 1 or any(s not in STRATEGIES for s in strategies):
        parser.error(f"--seeds must be >= 1 and --strategies a subset of {STRATEGIES}")
    scenario = str(ROOT / "scenes" / "autonomous.toml")
    variants = [strategy_pairs(s) + error_pairs(sigma) for s in strategies for sigma in SIGMAS_MM]
    offset_variants = [strategy_pairs("ours") + error_pairs(sigma) + [("strategy.start_offset_m", f"{offset:.2f}")]
                       for offset in OFFSETS_M for sigma in OFFSET_SIGMAS_MM]
    records = sweep(scenario, seeds=range(args.seeds), variants=variants, base_overrides=BASE,
                    workers=args.workers, out=args.out, address=args.address, quiet=args.quiet, plot=False)
    if args.offsets:
        records += sweep(scenario, seeds=range(args.offset_seeds), variants=offset_variants, base_overrides=BASE,
                         workers=args.workers, out=args.out, address=args.address, quiet=args.quiet, plot=False)
    write_summary_csv(summarize(records), args.out / "summary.csv")  # both sweeps in one table
    by_variant: dict[tuple, list[RunRecord]] = {}
    for record in records:
        by_variant.setdefault(tuple(record.variant.items()), []).append(record)

    def records_of(pairs):
        return by_variant[tuple((k, v) for k, v in pairs)]

    results = {s: [{"sigma_mm": sigma, **point(records_of(strategy_pairs(s) + error_pairs(sigma)))}
                   for sigma in SIGMAS_MM] for s in strategies}
    crossovers = {s: crossover(SIGMAS_MM, [r["success"] for r in results[s]]) for s in strategies}
    first_crossovers = {s: crossover(SIGMAS_MM, [r["first_success"] for r in results[s]])
                        if any(r["first_success"] is not None for r in results[s]) else "no data" for s in strategies}
    offsets = None
    if args.offsets:
        offsets = [{"start_offset_m": 0.06, "sigma_mm": sigma, **point(records_of(strategy_pairs("ours")
                                                                                + error_pairs(sigma)))}
                   for sigma in OFFSET_SIGMAS_MM]
        offsets += [{"start_offset_m": offset, "sigma_mm": sigma,
                     **point(records_of(strategy_pairs("ours") + error_pairs(sigma)
                                        + [("strategy.start_offset_m", f"{offset:.2f}")]))}
                    for offset in OFFSETS_M for sigma in OFFSET_SIGMAS_MM]
    if args.figure is not None and set(strategies) == set(STRATEGIES):
        figure(results, args.figure, args.seeds)
    if args.json:
        print(json.dumps({"seeds": args.seeds, "sigmas_mm": SIGMAS_MM, "results": results,
                          "crossover_90_mm": crossovers, "first_placement_crossover_90_mm": first_crossovers,
                          "start_offsets": offsets}, indent=2))
        return 0
    print(f"Placement success against the box pose error, {args.seeds} seeds per point:\n")
    print(table(results))
    def said(c):
        if isinstance(c, str):
            return c
        return "not within 12 mm" if c is None else ("already at 0 mm" if c == 0 else f"{c:.1f} mm")

    print("\nSigma at which pooled placement success falls below 90 %: "
          + ", ".join(f"{s}: {said(c)}" for s, c in crossovers.items()))
    print("... the first placement's success: " + ", ".join(f"{s}: {said(c)}" for s, c in first_crossovers.items()))
    if offsets:
        print("\nStart offset (ours):\n\n| start offset [m] | sigma [mm] | runs | placements | success (95 % CI) | "
              "cycle [s] |\n|---|---|---|---|---|---|")
        for r in offsets:
            print(f"| {r['start_offset_m']:.2f} | {r['sigma_mm']} | {r['runs']} | {r['placements']} | "
                  f"{_f(r['success'], '.2f')} ({r['success_ci95'][0]:.2f}-{r['success_ci95'][1]:.2f}) | "
                  f"{_f(r['cycle_time_s'], '.1f')} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
