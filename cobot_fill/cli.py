"""Command line: ``cobot-fill run SCENARIO.toml``, ``cobot-fill replay REPORT.json``, ``cobot-fill validate
SCENARIO.toml``, ``cobot-fill demo``, and, with the ``sweep`` extra, ``cobot-fill sweep SCENARIO.toml`` and
``cobot-fill tune SCENARIO.toml`` (``docs/experiments.md``).

``replay`` runs a report's own config and seed again and prints ``identical`` (exit 0) or the first key
that differs, with both values (exit 1; ``docs/report.md``).

Every failure is one line on stderr that names the file, key or action and the reason, with exit code 2
for what is wrong before anything is simulated (arguments, the scenario, output paths) and 3 for a run
that failed mid-way (its partial report still written when ``--report`` was given). No traceback reaches
the user.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict
from pathlib import Path

from cobot_fill.config import ConfigError, load_scenario

CONFIG_ERROR = 2
RUN_FAILED = 3
#: ``cobot-fill replay``: the replayed report differs from the one replayed.
REPLAY_DIFFERS = 1


class UsageError(Exception):
    """A command-line argument is wrong (exit code 2)."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument as one line (no usage block) and lets :func:`main` exit."""

    def error(self, message: str):  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message} (see --help)")


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _add_config_arguments(parser: argparse.ArgumentParser, *, scenario_required: bool) -> None:
    if scenario_required:
        parser.add_argument("scenario", help="scenario TOML file")
    else:
        parser.add_argument("scenario", nargs="?", default=None, help="scenario TOML file (default: built-in defaults)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config key, e.g. --set controller.damping_ratio=0.9 (repeatable)")


def _positive(name: str, kind: type = float):
    """An argparse type: a positive finite number (``kind`` int: a positive whole number)."""
    what, positive = ("whole number", "positive whole number") if kind is int else ("number", "positive finite number")

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a {what}, got {text!r}") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"{name} must be a {positive}, got {text!r}")
        return value

    return parse


def _load(args: argparse.Namespace, *, feasible: bool):
    """The validated scenario (and, with ``feasible``, checked to be able to work), or ConfigError naming
    the file."""
    from cobot_fill.task.feasibility import check_scenario

    overrides = list(args.overrides) + ([f"seed={args.seed}"] if getattr(args, "seed", None) is not None else [])
    where = str(Path(args.scenario)) if args.scenario is not None else "(defaults)"
    try:
        config = load_scenario(args.scenario, overrides)
        return check_scenario(config) if feasible else config
    except ConfigError as error:
        message = str(error)  # the loader names the file itself; the other checks do not
        raise ConfigError(message if message.startswith(where) else f"{where}: {message}") from None


def _output_path(text: str | None, flag: str) -> Path | None:
    """Check before simulating that ``text`` can be written: its folder exists and takes a file."""
    if text is None:
        return None
    path = Path(text)
    if path.is_dir():
        raise ConfigError(f"{flag} {text}: is a folder, not a file")
    folder = path.parent
    if not folder.is_dir():
        raise ConfigError(f"{flag} {text}: the folder {folder} does not exist")
    existed = path.exists()
    try:
        with path.open("a"):
            pass
    except OSError as error:
        raise ConfigError(f"{flag} {text}: cannot be written ({error.strerror or error})") from None
    if not existed:
        path.unlink()
    return path


def _cmd_demo(args: argparse.Namespace) -> int:
    from cobot_fill.demo import format_result, run_demo

    config = _load(args, feasible=False)
    result = run_demo(config, speed_m_per_s=args.speed)
    print(json.dumps(asdict(result), indent=2) if args.json else format_result(result))
    return 0


def _execute(config, args: argparse.Namespace, *, max_sim_s: float, rrd_path: Path | None = None):
    """Run ``config``'s scenario with the progress display; (the report or None, the failure or None)."""
    from cobot_fill.cell import Cell, freeze_allocations
    from cobot_fill.task.report import build_report

    cell = Cell(config)
    recording = None
    if rrd_path is not None or getattr(args, "spawn", False):
        from cobot_fill.task.recording import record_task

        recording = record_task(cell, path=rrd_path, spawn=getattr(args, "spawn", False))
    freeze_allocations()  # the process's run starts here: what exists now stays for the whole run
    interactive = sys.stdout.isatty() and not args.quiet
    last = [-1.0]

    def progress(t) -> None:
        if args.quiet or t.now - last[0] < (1.0 if interactive else 30.0):
            return
        last[0] = t.now
        line = f"t = {t.now:7.1f} s   placed {t.record.placed:3d}   state {t.state:<22}"
        print("\r" + line if interactive else line, end="" if interactive else "\n", flush=True)

    failure: str | None = None
    try:
        cell.run(max_sim_s=max_sim_s, progress=progress)
    except KeyboardInterrupt:
        failure = "interrupted"
    except Exception as error:  # the run failed mid-way: say where, keep what it did
        failure = f"{type(error).__name__}: {error}"
    finally:
        if recording is not None:
            recording.close()
    if interactive:
        print()
    try:
        report = build_report(cell)
    except Exception as error:  # a run that failed early may leave too little to report
        if failure is None:
            raise
        report, failure = None, f"{failure} (and no report: {type(error).__name__}: {error})"
    if failure is not None:
        failure = f"the run failed at t = {cell.now:.2f} s in state {cell.state}: {_one_line(failure)}"
    return report, failure


def _cmd_run(args: argparse.Namespace) -> int:
    config = _load(args, feasible=True)
    report_path = _output_path(args.report, "--report")
    rrd_path = _output_path(args.rrd, "--rrd")
    report, failure = _execute(config, args, max_sim_s=args.max_sim_s, rrd_path=rrd_path)
    if report_path is not None and report is not None:
        report_path.write_text(report.model_dump_json(indent=2))
    if failure is not None:
        written = f"; partial report in {report_path}" if report_path is not None and report is not None else ""
        print(f"cobot-fill: {args.scenario}: {failure}{written}", file=sys.stderr)
        return RUN_FAILED
    print(report.summary_text())
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from cobot_fill.experiments.replay import (
        config_edited,
        environment_changes,
        first_difference,
        max_sim_s_of,
        read_report,
        replay_config,
    )
    from cobot_fill.task.feasibility import check_scenario

    old = read_report(Path(args.report_file))
    if config_edited(old):
        print(f"cobot-fill: replay of {args.report_file}: note: its config is not the one it was run with (the hash "
              "in its provenance differs): replaying the config as it is now", file=sys.stderr)
    try:
        config = check_scenario(replay_config(old, args.overrides))
    except ConfigError as error:
        raise ConfigError(f"{args.report_file}: {error}") from None
    report_path = _output_path(args.report, "--report")
    report, failure = _execute(config, args, max_sim_s=max_sim_s_of(old))
    if report is None:
        print(f"cobot-fill: replay of {args.report_file}: {failure}", file=sys.stderr)
        return RUN_FAILED
    if report_path is not None:
        report_path.write_text(report.model_dump_json(indent=2))
    new = json.loads(report.model_dump_json())
    if failure is not None:
        print(f"cobot-fill: replay of {args.report_file}: {failure}", file=sys.stderr)
    difference = first_difference(old, new)
    changes = environment_changes(old.get("provenance"), new.get("provenance"))
    if difference is None:
        print("identical")
        return 0
    print(f"differs: {difference.text()}")
    for change in changes:
        print(f"  note: {change}")
    return REPLAY_DIFFERS


def _out_dir(text: str) -> Path:
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"--out {text}: is a file, not a folder")
    if not path.parent.is_dir():
        raise ConfigError(f"--out {text}: the folder {path.parent} does not exist")
    return path


def _sweep_errors(call):
    """Run ``call``; a SweepError becomes a usage error (exit 2), an interrupted sweep exit 3."""
    from cobot_fill.experiments.sweep import SweepError

    try:
        return call()
    except SweepError as error:
        raise UsageError(f"cobot-fill: {error}") from None


def _cmd_sweep(args: argparse.Namespace) -> int:
    from cobot_fill.experiments.sweep import parse_seeds, parse_vary, sweep

    out = _out_dir(args.out)
    _load(args, feasible=True)  # the base scenario first: its errors name the file

    def call():
        records = sweep(args.scenario, seeds=parse_seeds(args.seeds), vary=[parse_vary(v) for v in args.vary],
                        base_overrides=args.overrides, workers=args.workers, out=out, address=args.address,
                        max_sim_s=args.max_sim_s, quiet=args.quiet, retry_failed=args.retry_failed)
        failed = sum(not r.ok for r in records)
        print(f"{len(records)} runs ({failed} failed) in {out / 'runs.jsonl'}; {out / 'summary.csv'}")
        return 0

    return _sweep_errors(call)


def _cmd_tune(args: argparse.Namespace) -> int:
    from cobot_fill.experiments.sweep import parse_seeds
    from cobot_fill.experiments.tune import parse_param, tune

    out = _out_dir(args.out)
    _load(args, feasible=True)

    def call():
        result = tune(args.scenario, params=[parse_param(p) for p in args.param], trials=args.trials,
                      seeds=parse_seeds(args.seeds), objective=args.objective, base_overrides=args.overrides,
                      workers=args.workers, out=out, address=args.address, max_sim_s=args.max_sim_s,
                      quiet=args.quiet)
        print(result.text())
        return 0

    return _sweep_errors(call)


def _cmd_validate(args: argparse.Namespace) -> int:
    config = _load(args, feasible=True)
    print(f"{args.scenario}: valid (scenario {config.name!r}, seed {config.seed})")
    return 0


def _add_experiment_arguments(parser: argparse.ArgumentParser, *, out: str) -> None:
    parser.add_argument("--seeds", default="0:1", metavar="A:B", help="seeds A to B-1 of each variant (default 0:1)")
    parser.add_argument("--workers", type=_positive("--workers", int), default=1,
                        help="runs at a time (default 1; one CPU each)")
    parser.add_argument("--out", required=True, metavar="DIR", help=out)
    parser.add_argument("--address", default=None, metavar="ADDR",
                        help="an existing Ray cluster (default: start a local Ray with --workers CPUs)")
    parser.add_argument("--max-sim-s", type=_positive("--max-sim-s"), default=3600.0,
                        help="sim time limit per run [s]")
    parser.add_argument("--quiet", action="store_true", help="no progress display")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="cobot-fill", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    demo = sub.add_parser("demo", help="follow Cartesian waypoints under impedance control; print error and timing")
    _add_config_arguments(demo, scenario_required=False)
    demo.add_argument("--speed", type=_positive("--speed"), default=0.25, help="peak TCP speed [m/s] (default 0.25)")
    demo.add_argument("--json", action="store_true", help="print the result as JSON")
    demo.set_defaults(func=_cmd_demo)
    run = sub.add_parser("run", help="run a box-filling scenario; print a summary (and write a JSON report)")
    _add_config_arguments(run, scenario_required=True)
    run.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    run.add_argument("--report", metavar="OUT.json",
                     help="write the full report here (docs/report.md; schema: docs/report.schema.json)")
    run.add_argument("--quiet", action="store_true", help="no progress display")
    run.add_argument("--max-sim-s", type=_positive("--max-sim-s"), default=3600.0,
                     help="stop after this much sim time [s]")
    run.add_argument("--rrd", metavar="OUT.rrd", help="record the run for the rerun viewer (rerun OUT.rrd)")
    run.add_argument("--spawn", action="store_true", help="stream the run to a rerun viewer started for it")
    run.set_defaults(func=_cmd_run)
    sweep = sub.add_parser("sweep", help="many runs on Ray: the product of --vary values and seeds (sweep extra)")
    _add_config_arguments(sweep, scenario_required=True)
    _add_experiment_arguments(sweep, out="the sweep's folder: runs.jsonl, summary.csv, summary.png")
    sweep.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...",
                       help="values of a config key to run (repeatable: the cartesian product)")
    sweep.add_argument("--retry-failed", action="store_true", help="run the failed runs of the folder again")
    sweep.set_defaults(func=_cmd_sweep)
    tune = sub.add_parser("tune", help="tune config keys with optuna, trials evaluated on Ray (sweep extra)")
    _add_config_arguments(tune, scenario_required=True)
    _add_experiment_arguments(tune, out="the study's folder: study.db, runs.jsonl, best.toml, trials.png")
    tune.add_argument("--param", action="append", default=[], required=True, metavar="KEY=LOW:HIGH[:log]",
                      help="a float key to tune in [LOW, HIGH] (log: sampled on a log scale; repeatable)")
    tune.add_argument("--trials", type=_positive("--trials", int), default=20, help="trials in all (default 20)")
    tune.add_argument("--objective", default="default",
                      help="default (placement success, then peak place force, then cycle time), "
                           "success, fill, force or cycle")
    tune.set_defaults(func=_cmd_tune)
    replay = sub.add_parser("replay", help="run a report's scenario again from its own config and seed; print "
                                           "identical, or the first key that differs (exit 1)")
    replay.add_argument("report_file", metavar="REPORT.json", help="a report of cobot-fill run --report")
    replay.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="change a config key for the replay (repeatable)")
    replay.add_argument("--report", metavar="NEW.json", help="write the replay's report here")
    replay.add_argument("--quiet", action="store_true", help="no progress display")
    replay.set_defaults(func=_cmd_replay)
    validate = sub.add_parser("validate", help="check a scenario file without running it")
    _add_config_arguments(validate, scenario_required=True)
    validate.set_defaults(func=_cmd_validate)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return int(args.func(args))
    except UsageError as error:
        print(_one_line(error), file=sys.stderr)
        return CONFIG_ERROR
    except ConfigError as error:
        print(f"cobot-fill: {_one_line(error)}", file=sys.stderr)
        return CONFIG_ERROR
    except KeyboardInterrupt:
        print("cobot-fill: interrupted", file=sys.stderr)
        return RUN_FAILED
    except Exception as error:  # anything else: one line, never a traceback
        command = (argv if argv is not None else sys.argv[1:])[:1] or ["cobot-fill"]
        print(f"cobot-fill: {command[0]} failed: {type(error).__name__}: {_one_line(error)}", file=sys.stderr)
        return RUN_FAILED


if __name__ == "__main__":
    sys.exit(main())
