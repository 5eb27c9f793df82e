"""A sweep's summaries (``docs/experiments.md``): one row per variant as ``summary.csv``, and the main
metric per variant with its spread as ``summary.png`` (matplotlib, if installed)."""

from __future__ import annotations

import csv
import math
import os
import statistics
import sys
from collections import Counter, defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cobot_fill.experiments.runs import RunRecord, pooled_placements

INSTALL_HINT = "install the sweep extra: pip install \"cobot-fill[sweep]\" (in a checkout: pip install \".[sweep]\")"


SCENARIO_METRICS = ("fill_ratio", "placement_success_ratio", "cycle_time_mean_s", "peak_place_force_n", "jams")


def _spread(values: list[float]) -> tuple[float | None, float | None]:
    values = [v for v in values if v is not None and math.isfinite(v)]
    if not values:
        return None, None
    return statistics.fmean(values), statistics.stdev(values) if len(values) > 1 else 0.0


def summarize(records: Sequence[RunRecord], metrics: Sequence[str] = SCENARIO_METRICS) -> list[dict[str, Any]]:
    """One row per variant (in first-seen order): runs, failed runs, mean and standard deviation over the
    runs of each metric, the pooled placement success (all placements of the variant's runs), the
    placement failures and FSM failures by cause summed over the runs, and the run errors."""
    groups: dict[tuple, list[RunRecord]] = defaultdict(list)
    for record in records:
        groups[tuple(record.variant.items())].append(record)
    rows = []
    for variant, group in groups.items():
        done = [r.summary for r in group if r.ok and r.summary is not None]
        row: dict[str, Any] = {"variant": ", ".join(f"{k}={v}" for k, v in variant) or "(base)", **dict(variant),
                               "runs": len(group), "failed_runs": len(group) - len(done)}
        for metric in metrics:
            mean, std = _spread([s.get(metric) for s in done])
            row[f"{metric}_mean"], row[f"{metric}_std"] = mean, std
        if done and "placements" in done[0]:
            succeeded, placements = pooled_placements(done)
            row["placements"] = placements
            row["placement_success_pooled"] = succeeded / placements if placements else None
            causes, failures = Counter(), Counter()
            for s in done:
                causes.update(s["placement_failures"])
                failures.update(s["failures"])
            row["placement_failures"] = "; ".join(f"{k} x{v}" for k, v in causes.most_common())
            row["failures"] = "; ".join(f"{k} x{v}" for k, v in failures.most_common())
        errors = Counter(r.error for r in group if not r.ok)
        row["errors"] = "; ".join(f"{k} x{v}" for k, v in errors.most_common())
        rows.append(row)
    return rows


def write_summary_csv(rows: Sequence[dict[str, Any]], path: Path) -> None:
    columns: list[str] = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in columns})
    os.replace(tmp, path)


def write_summary_png(rows: Sequence[dict[str, Any]], path: Path, *, metric: str, title: str | None = None) -> bool:
    """The metric's mean per variant with the standard deviation as error bars; False without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print(f"sweep: no {path.name}: matplotlib is not installed ({INSTALL_HINT})", file=sys.stderr)
        return False
    names = [r["variant"] for r in rows]
    means = [r.get(f"{metric}_mean") for r in rows]
    stds = [r.get(f"{metric}_std") or 0.0 for r in rows]
    fig, ax = plt.subplots(figsize=(max(5.0, 0.9 * len(rows) + 2.5), 3.8), dpi=120)
    xs = range(len(rows))
    ax.errorbar(xs, [m if m is not None else math.nan for m in means], yerr=stds, fmt="o", capsize=4)
    ax.set_xticks(list(xs), names, rotation=30 if len(rows) > 3 else 0, ha="right" if len(rows) > 3 else "center",
                  fontsize=8)
    ax.set_ylabel(f"{metric}\n(mean ± std over seeds)", fontsize=8)
    if metric.endswith("_ratio"):
        ax.set_ylim(-0.03, 1.05)
    ax.set_xlim(-0.5, len(rows) - 0.5)
    ax.set_title(title or f"{metric} per variant ({sum(r['runs'] for r in rows)} runs)", fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return True


__all__ = ["INSTALL_HINT", "SCENARIO_METRICS", "summarize", "write_summary_csv", "write_summary_png"]
