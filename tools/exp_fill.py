#!/usr/bin/env python3
"""The robot at the packing bound: cartons, mixed items and 6 cm cylinders, three boxes each, one and two
layers, both placing rules, simulated to the end.

    python tools/exp_fill.py [--seeds 3] [--layers 1,2] [--rules paper,scored] [--mixes cartons,mixed,cylinders]
                             [--workers 2] [--out runs/fill] [--json]

Each run is a shipped scenario (``scenes/cartons.toml``, ``scenes/mixed.toml``, ``scenes/autonomous.toml``
for the cylinders) in a box of :data:`BOXES`, seed 0.., with ``strategy.rule`` set, run until the box is full
for the next item or the stream is used up. Two layers: ``task.max_layers = 2``, walls of 8 cm, filled to
13 cm, the camera 5 cm further over the box (as ``scenes/two_layers.toml``), twice the items. For the
cylinders one box, 0.305 x 0.220 m, holds more discs in hexagonal rows (18) than in square ones (15). The
runs go on ``cobot-fill sweep``'s engine (Ray, one fresh worker per run, resumable in ``--out``).

Printed per run: the conveyor's items in the box against the geometric bound (``fill_vs_bound``,
strategy/bound.py) and the gripper's (``fill_vs_gripper_bound``), placements that succeeded (judged on
ground truth against the goal, task/placement_judge.py), the mean cycle time and the end; then the checks,
over the ``scored`` runs: ``fill_vs_bound`` >= 0.90 for cartons and >= 0.85 for mixed items in every run,
placement success >= 98 % pooled, the hexagonal box filled to the hexagonal lattice's count, and the
default box of cylinders 20/20 with every placement a success. A verdict is PASS, FAIL or NOT MEASURED (a
run it needs failed or was not made), in ``--json`` as ``acceptance``; the exit code is 0 only when every
check passes. The table is in ``docs/strategy.md`` ("Rules").
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cobot_fill.experiments.runs import RunSpec, upgraded_summary  # noqa: E402
from cobot_fill.experiments.sweep import import_ray, run_tool_specs  # noqa: E402
from cobot_fill.experiments.verdicts import Verdict, over_runs, report_verdicts  # noqa: E402

SCENES = {"cartons": ROOT / "scenes" / "cartons.toml", "mixed": ROOT / "scenes" / "mixed.toml",
          "cylinders": ROOT / "scenes" / "autonomous.toml"}
#: Inner (length, width) of the boxes [m] per mix.
BOXES = {"cartons": ((0.285, 0.235), (0.305, 0.245), (0.335, 0.265)),
         "mixed": ((0.285, 0.235), (0.305, 0.245), (0.335, 0.265)),
         "cylinders": ((0.305, 0.245), (0.305, 0.220), (0.335, 0.265))}
HEXAGONAL_BOX = (0.305, 0.220)
DEFAULT_BOX = (0.305, 0.245)
#: Items on the conveyor per mix, one layer (two layers: twice as many).
COUNTS = {"cartons": 16, "mixed": 16, "cylinders": 24}
TWO_LAYERS = (("task.max_layers", "2"), ("scene.box.wall_height_m", "0.08"), ("scene.box.fill_height_m", "0.13"),
              ("scene.camera.x_m", "0.50"), ("scene.camera.y_m", "0.05"))
MAX_SIM_S = {1: 1200.0, 2: 2400.0}
TARGETS = {"cartons": 0.90, "mixed": 0.85}


def specs(mix: str, rule: str, layers: int, seeds: int) -> list[RunSpec]:
    count = COUNTS[mix] * layers
    extra = TWO_LAYERS if layers == 2 else ()
    return [RunSpec((("strategy.rule", rule), ("scene.box.inner_length_m", str(length)),
                     ("scene.box.inner_width_m", str(width)), ("scene.items.count", str(count)), *extra,
                     ("seed", str(seed))), seed)
            for length, width in BOXES[mix] for seed in range(seeds)]


def row(mix: str, rule: str, layers: int, record) -> dict:
    s = upgraded_summary(record.summary or {})
    variant = dict(record.variant)
    return {"mix": mix, "rule": rule, "layers": layers, "seed": record.seed, "ok": record.ok, "error": record.error,
            "box": (float(variant["scene.box.inner_length_m"]), float(variant["scene.box.inner_width_m"])),
            "in_box": s.get("items_in_box"), "stream_in_box": s.get("stream_items_in_box"),
            "passed_on": s.get("items_passed_on"),
            "bound": s.get("bound_items"), "bound_upper": s.get("bound_upper"), "fill_vs_bound": s.get("fill_vs_bound"),
            "gripper_bound": s.get("gripper_bound_items"), "fill_vs_gripper_bound": s.get("fill_vs_gripper_bound"),
            "placements": s.get("placements"), "placement_success": s.get("placement_success"),
            "cycle_s": s.get("cycle_time_mean_s"), "end": s.get("end_reason"), "failures": s.get("failures"),
            "wall_s": s.get("wall_time_s")}


def acceptance(rows: list[dict], expected: dict[tuple[str, int], int]) -> dict[str, Verdict]:
    """The checks over the ``scored`` rows (the module docstring); ``expected``: how many runs each (mix,
    layers) should have (a check over a mix with a missing or failed run is NOT MEASURED, not PASS)."""
    scored = [r for r in rows if r["rule"] == "scored"]

    def of(mix: str) -> tuple[list[dict], bool]:
        mine = [r for r in scored if r["mix"] == mix]
        wanted = sum(n for (m, _), n in expected.items() if m == mix)
        done = [r for r in mine if r["ok"] and r["fill_vs_bound"] is not None]
        return done, wanted > 0 and len(done) == wanted

    checks: dict[str, Verdict] = {}
    for mix, target in TARGETS.items():
        done, complete = of(mix)
        checks[f"{mix}: fill_vs_bound >= {target:.2f} in every run"] = over_runs(
            done, lambda r, t=target: r["fill_vs_bound"] >= t - 1e-9, complete=complete)
    finished = [r for r in scored if r["ok"] and r["placements"]]
    wanted = sum(expected.values())
    placed, succeeded = sum(r["placements"] for r in finished), sum(r["placement_success"] for r in finished)
    checks["placement success >= 98 % pooled"] = (
        succeeded >= 0.98 * placed if len(finished) == wanted and placed else None)
    cylinders, complete = of("cylinders")
    hexagonal = [r for r in cylinders if r["box"] == HEXAGONAL_BOX and r["layers"] == 1]
    checks["the hexagonal box filled to the hexagonal lattice's count"] = over_runs(
        hexagonal, lambda r: r["stream_in_box"] >= r["bound"], complete=complete and bool(hexagonal))
    default = [r for r in cylinders if r["box"] == DEFAULT_BOX and r["layers"] == 1]
    checks["the default box of cylinders 20/20, every placement a success"] = over_runs(
        default, lambda r: r["in_box"] == 20 and r["placement_success"] == r["placements"],
        complete=complete and bool(default))
    return checks


def line(r: dict) -> str:
    fill = "n/a" if r["fill_vs_bound"] is None else f"{r['stream_in_box']}/{r['bound']} ({r['fill_vs_bound']:.2f})"
    grip = "n/a" if r["gripper_bound"] is None else f"{r['stream_in_box']}/{r['gripper_bound']}"
    cycle = "n/a" if r["cycle_s"] is None else f"{r['cycle_s']:.1f} s"
    box = f"{r['box'][0]:.3f} x {r['box'][1]:.3f}"
    return (f"{r['mix']:>9} {r['rule']:>6} {r['layers']} layer(s) {box} seed {r['seed']}: bound {fill}, "
            f"gripper's {grip}, placements {r['placement_success']}/{r['placements']}, "
            f"passed on {r['passed_on'] if r['passed_on'] is not None else 'n/a'}, cycle {cycle}, "
            f"{r['end']}, failures {r['failures']}" + (f", ERROR {r['error']}" if r["error"] else ""))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--layers", default="1,2")
    parser.add_argument("--rules", default="paper,scored")
    parser.add_argument("--mixes", default=",".join(SCENES))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "fill")
    parser.add_argument("--address", default=None)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    layers = [int(n) for n in args.layers.split(",")]
    rules, mixes = args.rules.split(","), args.mixes.split(",")
    if not set(layers) <= {1, 2} or not set(rules) <= {"paper", "scored"} or not set(mixes) <= set(SCENES):
        parser.error(f"--layers from 1,2; --rules from paper,scored; --mixes from {','.join(SCENES)}")
    import_ray()
    rows, expected = [], {}
    for mix in mixes:
        for n in layers:
            for rule in rules:
                planned = specs(mix, rule, n, args.seeds)
                if rule == "scored":
                    expected[(mix, n)] = len(planned)
                records = run_tool_specs(planned, out=args.out / f"{mix}_{n}_layers_{rule}", scenario=SCENES[mix],
                                         tool="exp_fill", max_sim_s=MAX_SIM_S[n], workers=args.workers,
                                         address=args.address, quiet=args.json)
                rows += [row(mix, rule, n, r) for r in records]
    checks = acceptance(rows, expected)
    if args.json:
        print(json.dumps({"runs": rows, "acceptance": checks}, indent=1, default=str))
    else:
        for r in rows:
            print(line(r))
    return report_verdicts(checks, json_mode=args.json)


if __name__ == "__main__":
    sys.exit(main())
