"""Many runs on Ray, collected, resumable (``cobot-fill sweep``; ``docs/experiments.md``).

A sweep is the cartesian product of ``--vary`` values and seeds over one scenario with the ``--set``
overrides (:mod:`cobot_fill.experiments.runs`). Each run is one Ray task (its own worker process, so its
own MuJoCo and EGL context), at most ``--workers`` at a time. Results stream into ``DIR/runs.jsonl`` as
they finish (:class:`~cobot_fill.experiments.runs.ResultStore`: rewritten whole and renamed, so a killed
sweep leaves the previous complete file, never a partial line); running the same command again skips
the runs already there. ``DIR/sweep.json`` names the scenario and the ``--set`` overrides, so that a
folder never mixes two sweeps. At the end ``DIR/summary.csv`` and ``DIR/summary.png``
(:mod:`cobot_fill.experiments.summary`).

Ray is imported only here and in :mod:`cobot_fill.experiments.tune` (the optional ``sweep`` extra), and
only when runs start.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from cobot_fill.config import ConfigError, load_scenario
from cobot_fill.experiments.runs import (
    ResultStore,
    RunRecord,
    RunSpec,
    RunSummary,
    SweepError,
    parse_seeds,
    parse_vary,
    plan_runs,
)
from cobot_fill.experiments.summary import INSTALL_HINT, summarize, write_summary_csv, write_summary_png


def run_scenario_summary(scenario: str | None, max_sim_s: float, overrides: Sequence[str]) -> dict[str, Any]:
    """Run one scenario to its end in this process; its :class:`RunSummary` as a dict."""
    from cobot_fill.cell import Cell, freeze_allocations
    from cobot_fill.task.report import build_report

    cell = Cell(load_scenario(scenario, overrides))
    freeze_allocations()  # a worker's run starts here
    try:
        cell.run(max_sim_s=max_sim_s)
        return RunSummary.of(build_report(cell)).model_dump(mode="json")
    finally:
        cell.close()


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
        # max_calls=1: every run in a fresh worker process, with its own MuJoCo and EGL context, so that
        # nothing one run leaves in its process (a scenario run grows it by about 150 MB) reaches the next.
        remote = ray.remote(num_cpus=1, max_retries=0, max_calls=1)(_execute)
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


def run_tool_specs(specs: Sequence[RunSpec], *, out: Path, scenario: str | Path, tool: str, max_sim_s: float,
                   workers: int = 1, address: str | None = None, quiet: bool = False) -> list[RunRecord]:
    """A tool's runs of ``scenario`` (``tools/exp_*.py``): the folder ``out`` made, its manifest (the tool,
    the scenario, the time limit) checked, then :func:`run_specs` with :func:`run_scenario_summary` into
    ``out/runs.jsonl`` (resumed)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    check_manifest(out, {"scenario": str(scenario), "tool": tool, "max_sim_s": max_sim_s})
    return run_specs(specs, ResultStore(out / "runs.jsonl"), fn=run_scenario_summary,
                     args=(str(scenario), max_sim_s), workers=workers, address=address, quiet=quiet)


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


__all__ = ["INSTALL_HINT", "ResultStore", "RunRecord", "RunSpec", "RunSummary", "SweepError", "check_manifest",
           "import_ray", "parse_seeds", "parse_vary", "plan_runs", "run_scenario_summary", "run_specs",
           "run_tool_specs", "start_ray", "summarize", "sweep", "write_summary_csv", "write_summary_png"]
