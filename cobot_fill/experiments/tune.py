"""Tune config keys (``cobot-fill tune``; ``docs/experiments.md``): optuna proposes, Ray evaluates.

Each trial sets every ``--param`` key to a value optuna's TPE sampler proposes and runs the scenario for
each seed (one Ray task a run, :mod:`cobot_fill.experiments.sweep`); its value is the objective over those
runs. The study lives in ``DIR/study.db`` (SQLite) and the runs in ``DIR/runs.jsonl`` (a run already there,
same values and seed, is not run again), so a killed study resumes where it was: a trial that was running
when it died is failed and its values asked again. At the end ``DIR/best.toml`` holds the best values as a
TOML overlay (``include = ["DIR/best.toml"]`` in a scenario, or the ``--set`` list it prints) and
``DIR/trials.png`` the trials.

Objectives (all maximized; the study stores the score):

- ``default``: placement success first, then a lower peak place force, then a shorter cycle:
  ``success - 1e-4 * force[N] - 1e-6 * cycle[s]``, where success is pooled over the trial's placements
  (steps of 1 / placements, far above the other terms for forces under 100 N);
- ``success``, ``fill``: pooled placement success, mean fill;
- ``force``, ``cycle``: the negated mean peak place force [N], mean cycle time [s].
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cobot_fill.config import ConfigError, load_scenario
from cobot_fill.experiments.runs import pooled_placements
from cobot_fill.experiments.sweep import (
    INSTALL_HINT,
    ResultStore,
    RunRecord,
    RunSpec,
    SweepError,
    check_manifest,
    run_scenario_summary,
    run_specs,
)

OBJECTIVES = ("default", "success", "fill", "force", "cycle")
STUDY_NAME = "cobot-fill"


@dataclass(frozen=True)
class Param:
    key: str
    low: float
    high: float
    log: bool = False


def parse_param(text: str) -> Param:
    """``KEY=LOW:HIGH[:log]`` -> :class:`Param`."""
    key, sep, rest = text.partition("=")
    parts = rest.split(":")
    if not sep or not key.strip() or len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] != "log"):
        raise SweepError(f"--param {text!r}: expected KEY=LOW:HIGH or KEY=LOW:HIGH:log")
    try:
        low, high = float(parts[0]), float(parts[1])
    except ValueError:
        raise SweepError(f"--param {text!r}: LOW and HIGH must be numbers") from None
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise SweepError(f"--param {text!r}: expected finite LOW < HIGH")
    log = len(parts) == 3
    if log and low <= 0:
        raise SweepError(f"--param {text!r}: a log range needs LOW > 0")
    return Param(key.strip(), low, high, log)


def score(summaries: Sequence[dict[str, Any]], objective: str) -> float:
    """The objective's value over a trial's run summaries (the module docstring)."""
    succeeded, placements = pooled_placements(summaries)
    success = succeeded / placements if placements else 0.0

    def mean(key: str) -> float:
        values = [s[key] for s in summaries if s.get(key) is not None]
        return sum(values) / len(values) if values else math.inf

    if objective == "success":
        return success
    if objective == "fill":
        return mean("fill_ratio")
    if objective == "force":
        return -mean("peak_place_force_n")
    if objective == "cycle":
        return -mean("cycle_time_mean_s")
    force, cycle = mean("peak_place_force_n"), mean("cycle_time_mean_s")
    return success - 1e-4 * min(force, 1e4) - 1e-6 * min(cycle, 1e5)


def _value_text(value: float) -> str:
    return repr(float(value))


def overlay_toml(values: dict[str, float], header: Sequence[str]) -> str:
    """``{"a.b.c": 1.0}`` -> a TOML overlay (``[a.b]`` / ``c = 1.0``), with comment lines first."""
    tables: dict[str, list[str]] = {}
    for key, value in values.items():
        table, _, leaf = key.rpartition(".")
        tables.setdefault(table, []).append(f"{leaf} = {_value_text(value)}")
    lines = [f"# {h}" for h in header]
    for table, entries in tables.items():
        lines += ["", f"[{table}]"] if table else [""]
        lines += entries
    return "\n".join(lines) + "\n"


@dataclass
class TuneResult:
    trials: int
    best_value: float
    best_params: dict[str, float]
    overlay: Path
    plot: Path | None

    def text(self) -> str:
        sets = " ".join(f"--set {k}={_value_text(v)}" for k, v in self.best_params.items())
        return (f"{self.trials} trials; best value {self.best_value:.6g} with "
                + ", ".join(f"{k} = {v:.6g}" for k, v in self.best_params.items())
                + f"\nbest overlay: {self.overlay} (or: {sets})"
                + (f"\ntrials plot: {self.plot}" if self.plot else ""))


def _import_optuna():
    try:
        import optuna
    except ImportError:
        raise SweepError(f"optuna is not installed: {INSTALL_HINT}") from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


def _trial_specs(params: dict[str, float], seeds: Sequence[int]) -> list[RunSpec]:
    variant = tuple((k, _value_text(v)) for k, v in params.items())
    return [RunSpec(variant, seed) for seed in seeds]


def tune(scenario: str | None, *, params: Sequence[Param], trials: int, seeds: Iterable[int],
         objective: str = "default", base_overrides: Sequence[str] = (), workers: int = 1, out: Path,
         address: str | None = None, max_sim_s: float = 3600.0, quiet: bool = False,
         sampler_seed: int = 0) -> TuneResult:
    """``cobot-fill tune``: run trials until ``trials`` are complete in the study, write the best overlay."""
    from cobot_fill.task.feasibility import check_scenario

    if objective not in OBJECTIVES:
        raise SweepError(f"--objective {objective!r}: choose from {', '.join(OBJECTIVES)}")
    if not params:
        raise SweepError("give at least one --param KEY=LOW:HIGH[:log]")
    keys = [p.key for p in params]
    if len(set(keys)) != len(keys):
        raise SweepError("--param names a key twice")
    seeds = list(seeds)
    for corner in ({p.key: p.low for p in params}, {p.key: p.high for p in params}):  # both ends must validate
        try:
            check_scenario(load_scenario(scenario, _trial_specs(corner, seeds[:1])[0].overrides(base_overrides)))
        except ConfigError as error:
            raise ConfigError(f"--param range: {error}") from None
    optuna = _import_optuna()
    scenario = None if scenario is None else str(Path(scenario).resolve())
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    check_manifest(out, {"scenario": scenario, "set": list(base_overrides),
                         "params": [[p.key, p.low, p.high, p.log] for p in params], "seeds": seeds,
                         "objective": objective, "max_sim_s": max_sim_s}, name="tune.json")
    store = ResultStore(out / "runs.jsonl")
    study = optuna.create_study(study_name=STUDY_NAME, storage=f"sqlite:///{out / 'study.db'}",
                                direction="maximize", load_if_exists=True,
                                sampler=optuna.samplers.TPESampler(seed=sampler_seed))
    state = optuna.trial.TrialState
    for stale in study.get_trials(deepcopy=False, states=(state.RUNNING,)):  # killed mid-trial
        study.tell(stale.number, state=state.FAIL)
        study.enqueue_trial(stale.params)
    distributions = {p.key: optuna.distributions.FloatDistribution(p.low, p.high, log=p.log) for p in params}
    batch = max(1, workers // max(1, len(seeds)))

    def complete() -> int:
        return len(study.get_trials(deepcopy=False, states=(state.COMPLETE,)))

    while complete() < trials:
        asked = [study.ask(distributions) for _ in range(min(batch, trials - complete()))]
        specs = [spec for trial in asked for spec in _trial_specs(trial.params, seeds)]
        records = run_specs(specs, store, fn=run_scenario_summary, args=(scenario, max_sim_s),
                            base_overrides=base_overrides, workers=workers, address=address, quiet=quiet)
        by_id = {r.run_id: r for r in records}
        for trial in asked:
            done = [by_id[s.run_id] for s in _trial_specs(trial.params, seeds)]
            summaries = [r.summary for r in done if r.ok and r.summary]
            if not summaries:
                study.tell(trial, state=state.FAIL)
                print(f"tune: trial {trial.number} failed: {done[0].error}", file=sys.stderr)
                continue
            study.tell(trial, score(summaries, objective))
            if not quiet:
                print(f"tune: trial {trial.number} {trial.params} -> {study.trials[trial.number].value:.6g} "
                      f"({complete()}/{trials} complete)", file=sys.stderr, flush=True)
    best = study.best_trial
    best_params = {p.key: float(best.params[p.key]) for p in params}
    overlay = out / "best.toml"
    header = [f"cobot-fill tune: the best of {complete()} trials, trial {best.number}, {objective} objective "
              f"{best.value:.6g}", f"over seeds {seeds[0]}:{seeds[-1] + 1} of {scenario} with --set "
              f"{' '.join(base_overrides) or '(none)'}",
              'use: include = ["<this file>"] in a scenario, or the --set list cobot-fill tune printed']
    overlay.write_text(overlay_toml(best_params, header))
    plot = _plot_trials(study, params, out / "trials.png", objective)
    (out / "best.json").write_text(json.dumps({"trial": best.number, "value": best.value, "params": best_params},
                                              indent=2) + "\n")
    return TuneResult(complete(), float(best.value), best_params, overlay, plot)


def _plot_trials(study, params: Sequence[Param], path: Path, objective: str) -> Path | None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print(f"tune: no {path.name}: matplotlib is not installed ({INSTALL_HINT})", file=sys.stderr)
        return None
    import optuna

    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    fig, axes = plt.subplots(1, 1 + len(params), figsize=(3.6 * (1 + len(params)), 3.2), dpi=120)
    numbers, values = [t.number for t in done], [t.value for t in done]
    best = [max(values[:k + 1]) for k in range(len(values))]
    axes[0].plot(numbers, values, "o", label="trial")
    axes[0].step(numbers, best, where="post", label="best so far")
    axes[0].set_xlabel("trial")
    axes[0].set_ylabel(f"{objective} objective")
    axes[0].legend(fontsize=7)
    for ax, p in zip(axes[1:], params, strict=True):
        ax.scatter([t.params[p.key] for t in done], values, c=numbers, cmap="viridis")
        ax.set_xscale("log" if p.log else "linear")
        ax.set_xlabel(p.key, fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


__all__ = ["OBJECTIVES", "Param", "RunRecord", "TuneResult", "overlay_toml", "parse_param", "score", "tune"]
