"""Many runs on Ray, collected, resumable (``cobot-fill sweep``; ``docs/experiments.md``).

A sweep is the cartesian product of ``--vary`` values and seeds over one scenario with the ``--set``
overrides. Each run is one Ray task (its own worker process, so its own MuJoCo and EGL context). Results
stream into ``DIR/runs.jsonl`` as they finish, one :class:`RunRecord` per line; the file is rewritten
whole to a temporary file and renamed over the old one, so a killed sweep leaves the previous complete
file, never a partial line. A line carries a run id derived from the run's variant and seed: running the
same command again skips the runs already there. ``DIR/sweep.json`` names the scenario and the
``--set`` overrides, so that a folder never mixes two sweeps. At the end ``DIR/summary.csv`` gives one row
per variant and ``DIR/summary.png`` the main metric per variant with its spread.

Ray is imported only here and in :mod:`cobot_fill.experiments.tune` (the optional ``sweep`` extra).
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import statistics
import sys
import time
from collections import Counter, defaultdict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from cobot_fill.config import ConfigError, load_scenario

INSTALL_HINT = "install the sweep extra: pip install \"cobot-fill[sweep]\" (in a checkout: pip install \".[sweep]\")"


class SweepError(Exception):
    """A sweep cannot start or go on (bad arguments, a folder holding another sweep, Ray missing)."""


# ----- what a sweep runs -----

def parse_seeds(text: str) -> range:
    """``A:B`` -> seeds A, A+1, ..., B-1 (``N`` alone: 0..N-1)."""
    first, sep, last = text.partition(":")
    try:
        start, stop = (int(first), int(last)) if sep else (0, int(first))
    except ValueError:
        raise SweepError(f"--seeds {text!r}: expected A:B (seeds A to B-1), e.g. 0:4") from None
    if start < 0 or stop <= start:
        raise SweepError(f"--seeds {text!r}: expected 0 <= A < B")
    return range(start, stop)


def _split_top_level(text: str) -> list[str]:
    """Split on commas outside brackets and quotes (``[1, 2],[3, 4]`` is two values)."""
    parts, depth, quote, current = [], 0, "", []
    for char in text:
        if quote:
            quote = "" if char == quote else quote
        elif char in "\"'":
            quote = char
        elif char in "[{":
            depth += 1
        elif char in "]}":
            depth -= 1
        elif char == "," and depth == 0:
            parts.append("".join(current).strip())
            current = []
            continue
        current.append(char)
    parts.append("".join(current).strip())
    return parts


def parse_vary(text: str) -> tuple[str, list[str]]:
    """``KEY=V1,V2,...`` -> (KEY, [V1, V2, ...]); values are TOML (a bare word is a string)."""
    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep or not key or not values.strip():
        raise SweepError(f"--vary {text!r}: expected KEY=V1,V2,... e.g. controller.k_low_n_per_m=150,300")
    parts = _split_top_level(values)
    if any(not p for p in parts):
        raise SweepError(f"--vary {text!r}: an empty value")
    if len(set(parts)) != len(parts):
        raise SweepError(f"--vary {text!r}: a value is given twice")
    return key, parts


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: its variant (the varied keys and their values, as written), seed and id."""

    variant: tuple[tuple[str, str], ...]
    seed: int
    run_id: str = field(init=False)

    def __post_init__(self) -> None:
        key = json.dumps({"variant": [list(kv) for kv in self.variant], "seed": self.seed}, sort_keys=True)
        object.__setattr__(self, "run_id", hashlib.sha256(key.encode()).hexdigest()[:16])

    @property
    def variant_name(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.variant) or "(base)"

    def overrides(self, base: Sequence[str] = ()) -> list[str]:
        """The ``--set`` overrides of this run: the base ones, the variant's, then the seed."""
        return [*base, *(f"{k}={v}" for k, v in self.variant), f"seed={self.seed}"]


def plan_runs(vary: Sequence[tuple[str, Sequence[str]]], seeds: Iterable[int]) -> list[RunSpec]:
    """The cartesian product of every ``vary`` (key, values) and the seeds, seed by seed (so that a sweep
    stopped half-way has every variant at its first seeds)."""
    keys = [k for k, _ in vary]
    if len(set(keys)) != len(keys):
        raise SweepError(f"--vary names a key twice: {sorted(k for k in keys if keys.count(k) > 1)}")
    variants: list[tuple[tuple[str, str], ...]] = [()]
    for key, values in vary:
        variants = [(*v, (key, value)) for v in variants for value in values]
    return [RunSpec(variant, seed) for seed in seeds for variant in variants]  # seed by seed: a part is even


# ----- what a run gives back -----

class RunSummary(BaseModel):
    """A scenario run's headline figures, from its :class:`~cobot_fill.task.report.RunReport`."""

    model_config = ConfigDict(extra="forbid")

    scenario: str
    end_reason: str
    fill_ratio: float
    items_placed_robot: int
    items_in_box: int
    capacity: int
    placements: int
    placement_success: int
    placement_success_ratio: float | None
    jams: int = Field(description="placements let go on something above the floor (peg-in-hole)")
    placement_failures: dict[str, int]
    failures: dict[str, int]
    cycle_time_mean_s: float | None
    peak_place_force_n: float
    torque_within_limits: bool
    sim_time_s: float
    wall_time_s: float
    real_time_factor: float | None
    box_error_rms_m: float | None = Field(description="RMS of the injected box offsets (None: none injected)")
    placement_outcomes: list[str | None] | None = Field(
        default=None, description="each placement in order: its failure kind, None for a success")

    @classmethod
    def of(cls, report) -> RunSummary:
        drawn = report.perception_errors
        rms = (math.sqrt(statistics.fmean(e.box_dxy_m[0] ** 2 + e.box_dxy_m[1] ** 2 for e in drawn))
               if drawn else None)
        return cls(scenario=report.scenario, end_reason=report.end_reason, fill_ratio=report.fill_ratio,
                   items_placed_robot=report.items_placed_robot, items_in_box=report.items_in_box,
                   capacity=report.capacity, placements=len(report.placements),
                   placement_success=report.placement_success,
                   placement_success_ratio=report.placement_success_ratio,
                   jams=report.placement_failures.get("jam", 0), placement_failures=report.placement_failures,
                   failures=report.failures, cycle_time_mean_s=report.cycle_time_s.mean,
                   peak_place_force_n=report.peak_place_force_n,
                   torque_within_limits=report.torque_demand.within_limits, sim_time_s=report.sim_time_s,
                   wall_time_s=report.wall_time_s, real_time_factor=report.real_time_factor, box_error_rms_m=rms,
                   placement_outcomes=[p.failure for p in report.placements])


class RunRecord(BaseModel):
    """One line of ``runs.jsonl``."""

    model_config = ConfigDict(extra="forbid")

    run_id: str
    variant: dict[str, str] = Field(description="the varied keys and their values, as given to --vary")
    seed: int
    overrides: list[str] = Field(description="every override of the run (--set, --vary, the seed)")
    ok: bool
    error: str | None = Field(description="why the run failed (None: it finished)")
    wall_s: float = Field(description="the run's wall time in its worker [s]")
    summary: dict[str, Any] | None = Field(description="the run's figures (RunSummary for a scenario run)")


def run_scenario_summary(scenario: str | None, max_sim_s: float, overrides: Sequence[str]) -> dict[str, Any]:
    """Run one scenario to its end in this process; its :class:`RunSummary` as a dict."""
    from cobot_fill.task.box_filling import BoxFillingTask
    from cobot_fill.task.report import build_report

    task = BoxFillingTask(load_scenario(scenario, overrides))
    task.run(max_sim_s=max_sim_s)
    return RunSummary.of(build_report(task)).model_dump(mode="json")


def _short(exc: BaseException, limit: int = 300) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _execute(fn: Callable[..., dict[str, Any]], spec: RunSpec, overrides: list[str], args: tuple) -> dict[str, Any]:
    """A run in a worker: its record, with any exception as the run's error (a run never stops a sweep)."""
    start = time.perf_counter()
    try:
        summary, error = fn(*args, overrides), None
    except Exception as exc:  # recorded, the sweep goes on
        summary, error = None, f"{type(exc).__name__}: {' '.join(str(exc).split())}"
    return RunRecord(run_id=spec.run_id, variant=dict(spec.variant), seed=spec.seed, overrides=overrides,
                     ok=error is None, error=error, wall_s=time.perf_counter() - start,
                     summary=summary).model_dump(mode="json")


# ----- where results go -----

class ResultStore:
    """``runs.jsonl``: read tolerantly, written atomically (a whole new file renamed over the old)."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.records: dict[str, RunRecord] = {}
        self.dropped = 0
        """Lines of the file as found that were not whole records (a partial line from an older writer)."""
        if self.path.exists():
            for line in self.path.read_text().splitlines():
                try:
                    record = RunRecord.model_validate_json(line)
                except ValueError:
                    self.dropped += int(bool(line.strip()))
                    continue
                self.records[record.run_id] = record
            if self.dropped:
                self._write()

    def __contains__(self, run_id: str) -> bool:
        return run_id in self.records

    def add(self, record: RunRecord) -> None:
        self.records[record.run_id] = record
        self._write()

    def _write(self) -> None:
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("w") as f:
            for record in self.records.values():
                f.write(record.model_dump_json() + "\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)


# ----- Ray -----

def import_ray():
    try:
        import ray
    except ImportError:
        raise SweepError(f"Ray is not installed: {INSTALL_HINT}") from None
    return ray


def start_ray(workers: int, address: str | None):
    """Ray, started locally with ``workers`` CPUs or connected to the cluster at ``address``."""
    ray = import_ray()
    if not ray.is_initialized():
        import logging

        os.environ.setdefault("RAY_ACCEL_ENV_VAR_OVERRIDE_ON_ZERO", "0")
        ray.init(address=address, num_cpus=None if address else workers, include_dashboard=False,
                 log_to_driver=False, logging_level=logging.ERROR, configure_logging=True)
    return ray


class Progress:
    """Runs done, failures and the ETA, on one line (a terminal) or a line per run (a log)."""

    def __init__(self, total: int, skipped: int, quiet: bool, stream=sys.stderr) -> None:
        self.total, self.skipped, self.quiet, self.stream = total, skipped, quiet, stream
        self.done = self.failed = 0
        self.start = time.perf_counter()
        self.tty = stream.isatty()

    def update(self, record: RunRecord) -> None:
        self.done += 1
        self.failed += int(not record.ok)
        if self.quiet:
            return
        elapsed = time.perf_counter() - self.start
        left = self.total - self.skipped - self.done
        eta = elapsed / self.done * left
        line = (f"sweep: {self.skipped + self.done}/{self.total} runs ({self.skipped} from before), "
                f"{self.failed} failed, {elapsed:.0f} s, ETA {eta:.0f} s")
        if not self.tty:
            line += f" | {record.run_id} {'ok' if record.ok else 'FAILED: ' + (record.error or '')}"
        print("\r" + line if self.tty else line, end="" if self.tty else "\n", file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty and not self.quiet and self.done:
            print(file=self.stream)


WORKER_FAILED = "worker failed: "


def _again(record: RunRecord, retry_failed: bool) -> bool:
    """Whether a recorded run runs again: a failed one with ``retry_failed``; one whose worker died
    (the node went away, the process crashed) always, since that may not have been the run's doing."""
    return not record.ok and (retry_failed or (record.error or "").startswith(WORKER_FAILED))


def run_specs(specs: Sequence[RunSpec], store: ResultStore, *, fn: Callable[..., dict[str, Any]], args: tuple,
              base_overrides: Sequence[str] = (), workers: int = 1, address: str | None = None,
              quiet: bool = False, retry_failed: bool = False) -> list[RunRecord]:
    """Run every spec not already in ``store`` (a failed one again with ``retry_failed``, one whose worker
    died always) as Ray tasks,
    at most ``workers`` at a time, each ``fn(*args, overrides)`` in a worker; add each record to the store
    as it finishes. Returns the store's records of ``specs``, in their order."""
    todo = [s for s in specs if s.run_id not in store or _again(store.records[s.run_id], retry_failed)]
    progress = Progress(len(specs), len(specs) - len(todo), quiet)
    if todo:
        ray = start_ray(workers, address)
        remote = ray.remote(num_cpus=1, max_retries=0)(_execute)
        fn_ref = ray.put(fn)
        pending: dict[Any, RunSpec] = {}
        queue = list(todo)
        try:
            while queue or pending:
                while queue and len(pending) < workers:
                    spec = queue.pop(0)
                    pending[remote.remote(fn_ref, spec, spec.overrides(base_overrides), args)] = spec
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    spec = pending.pop(ref)
                    try:
                        record = RunRecord.model_validate(ray.get(ref))
                    except Exception as exc:  # the worker itself died: recorded like a failed run
                        record = RunRecord(run_id=spec.run_id, variant=dict(spec.variant), seed=spec.seed,
                                           overrides=spec.overrides(base_overrides), ok=False,
                                           error=f"{WORKER_FAILED}{type(exc).__name__}: {_short(exc)}",
                                           wall_s=0.0,
                                           summary=None)
                    store.add(record)
                    progress.update(record)
        finally:
            progress.close()
            for ref in pending:
                ray.cancel(ref, force=True)
    return [store.records[s.run_id] for s in specs]


# ----- the sweep command -----

MANIFESTS = ("sweep.json", "tune.json")


def check_manifest(out: Path, manifest: dict[str, Any], name: str = "sweep.json") -> None:
    """Write the manifest ``name`` in a new folder; in an old one, refuse another sweep's (or study's)."""
    path = out / name
    for other in MANIFESTS:
        if other != name and (out / other).exists():
            raise SweepError(f"--out {out}: holds a {other.removesuffix('.json')} (its {other}); use another folder")
    if path.exists():
        old = json.loads(path.read_text())
        if old != manifest:
            changed = sorted(k for k in set(old) | set(manifest) if old.get(k) != manifest.get(k))
            raise SweepError(f"--out {out}: holds another sweep ({', '.join(changed)} differ); use another folder")
        return
    path.write_text(json.dumps(manifest, indent=2) + "\n")


def _file_digest(path: str | None) -> str | None:
    return None if path is None else hashlib.sha256(Path(path).read_bytes()).hexdigest()


def sweep(scenario: str | None, *, seeds: Iterable[int], vary: Sequence[tuple[str, Sequence[str]]] = (),
          variants: Sequence[Sequence[tuple[str, str]]] | None = None, base_overrides: Sequence[str] = (),
          workers: int = 1, out: Path, address: str | None = None, max_sim_s: float = 3600.0,
          quiet: bool = False, retry_failed: bool = False, plot: bool = True) -> list[RunRecord]:
    """``cobot-fill sweep``: validate every variant, run what is not done, write the summaries.
    ``variants`` (for tools: each a list of (key, value) set together) replaces the product of ``vary``."""
    from cobot_fill.task.feasibility import check_scenario

    if workers < 1:
        raise SweepError("--workers must be at least 1")
    seeds = list(seeds)
    specs = (plan_runs(vary, seeds) if variants is None else
             [RunSpec(tuple((k, str(v)) for k, v in variant), seed) for seed in seeds for variant in variants])
    for spec in {s.variant: s for s in specs}.values():  # a bad value fails before anything runs
        try:
            check_scenario(load_scenario(scenario, spec.overrides(base_overrides)))
        except ConfigError as error:
            raise ConfigError(f"variant {spec.variant_name}: {error}") from None
    scenario = None if scenario is None else str(Path(scenario).resolve())  # workers start elsewhere
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    check_manifest(out, {"scenario": scenario,
                         "scenario_sha256": _file_digest(scenario), "set": list(base_overrides),
                         "max_sim_s": max_sim_s})
    store = ResultStore(out / "runs.jsonl")
    import_ray()  # say how to install Ray before anything else happens
    records = run_specs(specs, store, fn=run_scenario_summary, args=(scenario, max_sim_s),
                        base_overrides=base_overrides, workers=workers, address=address, quiet=quiet,
                        retry_failed=retry_failed)
    rows = summarize(records)
    write_summary_csv(rows, out / "summary.csv")
    if plot:
        write_summary_png(rows, out / "summary.png", metric="placement_success_ratio")
    return records


# ----- summaries -----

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
            placements = sum(s["placements"] for s in done)
            row["placements"] = placements
            row["placement_success_pooled"] = (sum(s["placement_success"] for s in done) / placements
                                               if placements else None)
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


__all__ = ["ResultStore", "RunRecord", "RunSpec", "RunSummary", "SweepError", "parse_seeds", "parse_vary",
           "plan_runs", "run_specs", "run_scenario_summary", "summarize", "sweep", "write_summary_csv",
           "write_summary_png"]
