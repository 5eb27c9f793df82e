#!/usr/bin/env python3
"""Safety with a co-worker who is not polite, at scale: randomized variants of ``scenes/busy_human.toml``.

    python tools/exp_safety.py [--seeds 20 | --only SEED ...] [--workers 2] [--out runs/safety] [--json]

Per seed, the timeline of ``busy_human.toml`` with its troubles drawn afresh (``numpy`` generator of the
seed): each push's robot body (the hand or link 4), speed (0.25, 0.5 or 1.0 m/s) and the arm's state it
waits for (a free motion, a slide, a lowering), and every action's delay (0-3 s); the scenario's seed is
the seed too (camera noise, where the human puts items). Runs on ``cobot-fill sweep``'s engine (Ray, one
fresh worker per run, resumable in ``--out``).

Printed per run and over all: the peak transient and quasi-static contact force per body region against
ISO/TS 15066 (hand 140 N, forearm 160 N; transient twice that), the longest contact, the slowest reflex
after a contact crossed its threshold, the longest a stopped motion went on waiting after the human had
left the monitored volume, fill against capacity, items lost, and the impedance law's torque demand
outside reflexes; then each acceptance check of the issue with its verdict: PASS, FAIL (a run missed it)
or NOT MEASURED (none missed it, but a run failed or is missing), in ``--json`` as ``acceptance`` (true,
false, null). The exit code is 0 only when every check passes.
"""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cobot_fill.experiments.runs import RunSpec  # noqa: E402
from cobot_fill.experiments.sweep import import_ray, run_tool_specs  # noqa: E402
from cobot_fill.experiments.verdicts import Verdict, over_runs, report_verdicts  # noqa: E402

SCENARIO = ROOT / "scenes" / "busy_human.toml"
SPEEDS = (0.25, 0.5, 1.0)
BODIES = ("hand", "link4")
STATES = ("free_motion", "slide", "contact")
LIMITS = {"hand": 140.0, "forearm": 160.0}
MAX_SIM_S = 1500.0


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(value)


def randomized_actions(seed: int) -> list[dict]:
    """The scenario's actions with the pushes' body, speed and trigger state and every delay drawn."""
    actions = tomllib.loads(SCENARIO.read_text())["human"]["actions"]
    rng = np.random.default_rng([seed, 0x5AFE])
    drawn = []
    for action in actions:
        action = dict(action)
        action["delay_s"] = round(float(action.get("delay_s", 0.0) + rng.uniform(0.0, 3.0)), 2)
        if action["action"] == "reach_to_robot":
            action["robot_body"] = str(rng.choice(BODIES))
            action["speed_m_per_s"] = float(rng.choice(SPEEDS))
            action["during"] = str(rng.choice(STATES))
        drawn.append(action)
    return drawn


def actions_override(actions: list[dict]) -> str:
    tables = ["{" + ", ".join(f"{k} = {_toml_value(v)}" for k, v in a.items()) + "}" for a in actions]
    return "[" + ", ".join(tables) + "]"


def acceptance(runs: list[dict]) -> dict[str, Verdict]:
    """The issue's checks over every run's summary: False when a finished run misses, else None (not
    measured) when a run failed, lacks its safety figures or there is none, else True."""
    summaries = [r["summary"] for r in runs if r.get("ok") and r.get("summary") and r["summary"].get("safety")]
    safety = [s["safety"] for s in summaries]
    complete = bool(runs) and len(summaries) == len(runs)

    def over(values, passes):
        return over_runs(values, passes, complete=complete)

    return {
        "quasi-static < 140 N hand, < 160 N forearm": over(
            safety, lambda s: all(s["peak_quasi_static_n"][k] < v for k, v in LIMITS.items())),
        "transient < twice those": over(safety, lambda s: all(s["peak_transient_n"][k] < 2 * v
                                                              for k, v in LIMITS.items())),
        "every crossing answered by a reflex within 10 ms": over(safety, lambda s: s["unanswered_contacts"] == 0),
        "no contact over 5 s": over(safety, lambda s: s["longest_contact_s"] <= 5.0),
        "no stopped motion waits over 1.5 s after the human left": over(
            safety, lambda s: (s["max_stop_after_human_left_s"] or 0.0) <= 1.5 and s["timed_out_stops"] == 0),
        "fill >= 95 % of capacity": over(summaries, lambda s: s["items_in_box"] >= 0.95 * s["capacity"]),
        "no item lost": over(safety, lambda s: s["items_lost"] == 0),
        "torque demand within limits outside reflexes": over(summaries, lambda s: bool(s["torque_within_limits"])),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--only", type=int, nargs="+", default=None, metavar="SEED",
                        help="run these seeds instead of 0..seeds-1 (to look again at some)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "safety")
    parser.add_argument("--address", default=None)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    specs = [RunSpec((("human.actions", actions_override(randomized_actions(seed))), ("seed", str(seed))), seed)
             for seed in (args.only if args.only else range(args.seeds))]
    import_ray()
    records = run_tool_specs(specs, out=args.out, scenario=SCENARIO, tool="exp_safety", max_sim_s=MAX_SIM_S,
                             workers=args.workers, address=args.address, quiet=args.json)
    runs = [r.model_dump() for r in records]
    rows = []
    for record in records:
        s = record.summary or {}
        safety = s.get("safety") or {}
        rows.append({"seed": record.seed, "ok": record.ok, "error": record.error,
                     "fill": f"{s.get('items_in_box')}/{s.get('capacity')}", **safety,
                     "torque_within_limits": s.get("torque_within_limits"),
                     "placement_success": f"{s.get('placement_success')}/{s.get('placements')}",
                     "failures": s.get("failures")})
    checks = acceptance(runs)
    over = {"runs": len(rows), "peak_transient_n": {k: max((r.get("peak_transient_n", {}).get(k, 0.0) for r in rows),
                                                          default=0.0) for k in LIMITS},
            "peak_quasi_static_n": {k: max((r.get("peak_quasi_static_n", {}).get(k, 0.0) for r in rows), default=0.0)
                                    for k in LIMITS},
            "longest_contact_s": max((r.get("longest_contact_s", 0.0) for r in rows), default=0.0),
            "max_reflex_latency_s": max((r["max_reflex_latency_s"] for r in rows
                                         if r.get("max_reflex_latency_s") is not None), default=None),
            "max_stop_after_human_left_s": max((r["max_stop_after_human_left_s"] for r in rows
                                                if r.get("max_stop_after_human_left_s") is not None), default=None),
            "contacts": sum(r.get("contacts", 0) for r in rows), "crossed": sum(r.get("crossed", 0) for r in rows),
            "reflexes": sum(r.get("reflexes", 0) for r in rows)}
    result = {"runs": rows, "over_all": over, "acceptance": checks}
    if args.json:
        print(json.dumps(result, indent=1, default=str))
    else:
        for r in rows:
            print(f"seed {r['seed']:>2}: fill {r['fill']}, placements {r['placement_success']}, "
                  f"peak T {r.get('peak_transient_n')}, Q {r.get('peak_quasi_static_n')}, "
                  f"longest {r.get('longest_contact_s', 0):.2f} s, latency {r.get('max_reflex_latency_s')}, "
                  f"after left {r.get('max_stop_after_human_left_s')}, lost {r.get('items_lost')}, "
                  f"contacts {r.get('contacts')} ({r.get('contacts_by_activity')}), torque ok "
                  f"{r['torque_within_limits']}" + (f", ERROR {r['error']}" if r["error"] else ""))
        print("over all:", json.dumps(over, default=str))
    return report_verdicts(checks, json_mode=args.json)


if __name__ == "__main__":
    sys.exit(main())
