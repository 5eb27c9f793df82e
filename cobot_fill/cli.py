"""Command line: ``cobot-fill demo``, ``cobot-fill validate SCENARIO.toml``."""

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
