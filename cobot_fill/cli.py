"""Command line: ``cobot-fill demo``, ``cobot-fill run SCENARIO.toml``, ``cobot-fill validate SCENARIO.toml``."""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict

from cobot_fill.config import ConfigError, load_scenario


def _add_config_arguments(parser: argparse.ArgumentParser, *, scenario_required: bool) -> None:
    if scenario_required:
        parser.add_argument("scenario", help="scenario TOML file")
    else:
        parser.add_argument("scenario", nargs="?", default=None, help="scenario TOML file (default: built-in defaults)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config key, e.g. --set controller.damping_ratio=0.9 (repeatable)")


def _cmd_demo(args: argparse.Namespace) -> int:
    from cobot_fill.demo import format_result, run_demo

    config = load_scenario(args.scenario, args.overrides)
    result = run_demo(config, speed_m_per_s=args.speed)
    print(json.dumps(asdict(result), indent=2) if args.json else format_result(result))
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from cobot_fill.task.box_filling import BoxFillingTask, report

    overrides = list(args.overrides) + ([f"seed={args.seed}"] if args.seed is not None else [])
    config = load_scenario(args.scenario, overrides)
    task = BoxFillingTask(config)
    recording = None
    if args.rrd or args.spawn:
        from cobot_fill.task.recording import record_task

        recording = record_task(task, path=args.rrd, spawn=args.spawn)
    interactive = sys.stdout.isatty() and not args.quiet
    last = [-1.0]

    def progress(t) -> None:
        if args.quiet or t.now - last[0] < (1.0 if interactive else 30.0):
            return
        last[0] = t.now
        line = f"t = {t.now:7.1f} s   placed {t.record.placed:3d}   state {t.state:<22}"
        print("\r" + line if interactive else line, end="" if interactive else "\n", flush=True)

    try:
        task.run(max_sim_s=args.max_sim_s, progress=progress)
    finally:
        if recording is not None:
            recording.close()
    if interactive:
        print()
    result = report(task)
    if args.report:
        with open(args.report, "w") as handle:
            json.dump(result, handle, indent=2)
    summary = {k: result[k] for k in ("scenario", "seed", "end_reason", "items_placed_robot", "items_in_box",
                                       "items_upright", "capacity", "fill_ratio", "compactness", "failures",
                                       "sim_time_s", "wall_time_s", "real_time_factor", "peak_place_force_n",
                                       "items_placed_human", "peak_human_contact_force_n")}
    summary["pauses"] = result["pauses"]["count"]
    summary["reflexes"] = len(result["reflexes"])
    summary["cycle_time_mean_s"] = result["cycle_time_s"]["mean"]
    width = max(len(k) for k in summary)
    print("\n".join(f"  {k:<{width}}  {v:.3f}" if isinstance(v, float) else f"  {k:<{width}}  {v}"
                    for k, v in summary.items()))
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    config = load_scenario(args.scenario, args.overrides)
    print(f"{args.scenario}: valid (scenario {config.name!r}, seed {config.seed})")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cobot-fill", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="follow Cartesian waypoints under impedance control; print error and timing")
    _add_config_arguments(demo, scenario_required=False)
    demo.add_argument("--speed", type=float, default=0.25, help="peak TCP speed [m/s] (default 0.25)")
    demo.add_argument("--json", action="store_true", help="print the result as JSON")
    demo.set_defaults(func=_cmd_demo)
    run = sub.add_parser("run", help="run a box-filling scenario; print a summary (and write a JSON report)")
    _add_config_arguments(run, scenario_required=True)
    run.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    run.add_argument("--report", metavar="OUT.json", help="write the full report (BRIEF section 9) here")
    run.add_argument("--quiet", action="store_true", help="no progress display")
    run.add_argument("--max-sim-s", type=float, default=3600.0, help="stop after this much sim time [s]")
    run.add_argument("--rrd", metavar="OUT.rrd", help="record the run for the rerun viewer (rerun OUT.rrd)")
    run.add_argument("--spawn", action="store_true", help="stream the run to a rerun viewer started for it")
    run.set_defaults(func=_cmd_run)
    validate = sub.add_parser("validate", help="check a scenario file without running it")
    _add_config_arguments(validate, scenario_required=True)
    validate.set_defaults(func=_cmd_validate)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except ConfigError as error:
        print(f"cobot-fill: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
