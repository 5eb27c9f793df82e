#!/usr/bin/env python3
"""The fault matrix (``docs/faults.md``): the default box (``scenes/autonomous.toml``) with each injected fault
at two rates, the two acceptance conditions (slips at 10 % of carries; 20 % dropped frames with depth holes
on 20 % of frames), all faults together, and the clean run, over several seeds.

    python tools/exp_faults.py [--seeds 10] [--variants clean,slip_10,...] [--workers 2] [--out runs/faults]
                               [--json]

Runs on ``cobot-fill sweep``'s engine (Ray, one fresh worker per run, resumable in ``--out``: more seeds later
reuse the runs already made). Per variant: fill (the stream's items in the box / the bound), placement
success, the items not in the box at the end and where they are (the item ledger), items unaccounted for,
the faults injected and seen (frames rejected, blind monitor looks, looks again for the marker), the
recovery times (a fit frame, the marker, a dropped item picked up again), and how the runs ended (early:
anything but "box full"). Then each acceptance check with its verdict (PASS, FAIL, NOT MEASURED); the exit
code is 0 only when every check passes.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cobot_fill.experiments.runs import RunSpec  # noqa: E402
from cobot_fill.experiments.sweep import import_ray, run_tool_specs  # noqa: E402
from cobot_fill.experiments.verdicts import Verdict, report_verdicts, verdict_of  # noqa: E402
from cobot_fill.task.causes import Cause  # noqa: E402

SCENARIO = ROOT / "scenes" / "autonomous.toml"
MAX_SIM_S = 900.0
#: Each fault's two rates (the keys of ``[faults]`` each sets), by name.
FAULTS: dict[str, tuple[dict[str, str], dict[str, str]]] = {
    "dropped_frames": ({"faults.camera.dropped_frame_rate": "0.1"}, {"faults.camera.dropped_frame_rate": "0.2"}),
    "frozen_camera": ({"faults.camera.frozen_per_min": "1"}, {"faults.camera.frozen_per_min": "3"}),
    "depth_holes": ({"faults.camera.hole_rate": "0.1"}, {"faults.camera.hole_rate": "0.2"}),
    "marker_occluded": ({"faults.camera.marker_occluded_per_min": "1"},
                        {"faults.camera.marker_occluded_per_min": "3"}),
    "slip": ({"faults.gripper.slip_probability": "0.05"}, {"faults.gripper.slip_probability": "0.1"}),
    "fingers_not_closing": ({"faults.gripper.close_fail_probability": "0.05"},
                            {"faults.gripper.close_fail_probability": "0.1"}),
    "on_its_side": ({"faults.belt.on_side_probability": "0.05"}, {"faults.belt.on_side_probability": "0.1"}),
    "touching": ({"faults.belt.touching_probability": "0.05"}, {"faults.belt.touching_probability": "0.1"}),
    "belt_gap": ({"faults.belt.gap_per_min": "0.5"}, {"faults.belt.gap_per_min": "1"}),
    "knocked": ({"faults.box.knock_per_min": "0.5"}, {"faults.box.knock_per_min": "1"}),
}
#: The log's kind each fault writes when it happens (``sim/faults.py``).
KIND = {"dropped_frames": "frame dropped", "frozen_camera": "camera frozen", "depth_holes": "depth holes",
        "marker_occluded": "marker occluded", "slip": "slipped (fault)", "fingers_not_closing": "fingers did not close",
        "on_its_side": "arrived on its side", "touching": "arrived touching", "belt_gap": "belt gap",
        "knocked": "knocked (fault)"}
RATES = ("low", "high")
#: The failures a slipped item left in the box or on the bench for want of room for the fingers says.
NO_ROOM = (str(Cause.DROPPED_NO_ROOM), str(Cause.DROPPED_NO_ROOM_BENCH))


def _no_room(failures: dict) -> int:
    return sum(failures.get(cause, 0) for cause in NO_ROOM)


def variants() -> dict[str, dict[str, str]]:
    """name -> the keys it sets, in the table's order."""
    out: dict[str, dict[str, str]] = {"clean": {}}
    for name, pair in FAULTS.items():
        for rate, keys in zip(RATES, pair, strict=True):
            out[f"{name}_{rate}"] = keys
    out["slip_10"] = {"faults.gripper.slip_probability": "0.1"}
    out["frames_20"] = {"faults.camera.dropped_frame_rate": "0.2", "faults.camera.hole_rate": "0.2"}
    out["all"] = {k: v for _, high in FAULTS.values() for k, v in high.items()}
    return out


def recovered(name: str, summary: dict) -> bool:
    """Whether a run shows the fault ``name`` seen and got over: the run went on to its end with every item
    accounted for, and the fault's own evidence."""
    faults, failures = summary.get("faults") or {}, summary.get("failures") or {}
    rejected = faults.get("frames_rejected", {})
    evidence = {
        "dropped_frames": rejected.get("stale frame", 0) > 0,
        "frozen_camera": rejected.get("frozen frame", 0) > 0,
        "depth_holes": faults.get("injected", {}).get("depth holes", 0) > 0,
        "marker_occluded": bool(faults.get("marker_waits_s")),
        "slip": faults.get("slips_picked_again", 0) > 0,
        "fingers_not_closing": failures.get("grasp failed", 0) > 0,
    }.get(name, True)
    return evidence and summary.get("items_unaccounted") == 0 and not summary["end_reason"].startswith("gave up")


def _picked_every_slip(summary: dict) -> bool:
    """Whether a run picked up again as many slipped items as came to rest on the bench or in the box, bar those
    it found there with no room for the fingers."""
    faults, failures = summary.get("faults") or {}, summary.get("failures") or {}
    landed = faults.get("slips_landed", {})
    return faults.get("slips_picked_again", 0) >= landed.get("bench", 0) + landed.get("box", 0) - _no_room(failures)


def _mean(values) -> float | None:
    values = [v for v in values if v is not None]
    return statistics.fmean(values) if values else None


def _row(name: str, records: list) -> dict:
    done = [r.summary for r in records if r.ok and r.summary is not None]
    places, ends, injected = Counter(), Counter(), Counter()
    waits: dict[str, list[float]] = {"frame": [], "marker": [], "dropped item": []}
    for s in done:
        places.update({k: v for k, v in (s.get("item_places") or {}).items() if not k.startswith("in the box")})
        ends[s["end_reason"]] += 1
        faults = s.get("faults") or {}
        injected.update(faults.get("injected", {}))
        waits["frame"].append(faults.get("frames_waited_s", 0.0))
        waits["marker"] += faults.get("marker_waits_s", [])
        waits["dropped item"] += faults.get("dropped_recovery_s", [])
    return {"variant": name, "runs": len(records), "errors": [r.error for r in records if not r.ok],
            "fill_vs_bound": _mean(s.get("fill_vs_bound") for s in done),
            "placement_success": _mean(s.get("placement_success_ratio") for s in done),
            "not_in_box": dict(places), "unaccounted": sum(s.get("items_unaccounted") or 0 for s in done),
            "injected": dict(injected), "ends": dict(ends),
            "slips": sum((s.get("faults") or {}).get("slips", 0) for s in done),
            "slips_on_bench": sum((s.get("faults") or {}).get("slips_landed", {}).get("bench", 0) for s in done),
            "slips_in_box": sum((s.get("faults") or {}).get("slips_landed", {}).get("box", 0) for s in done),
            "slips_no_room": sum(_no_room(s.get("failures") or {}) for s in done),
            "slips_picked_again": sum((s.get("faults") or {}).get("slips_picked_again", 0) for s in done),
            "recovery_s": {k: _mean(v) for k, v in waits.items()}}


def acceptance(rows: dict[str, dict], records: dict[str, list]) -> dict[str, Verdict]:
    def measured(*names):
        return all(n in rows and rows[n]["runs"] > 0 for n in names)

    checks: dict[str, Verdict] = {}
    seen = {n: any(KIND[n] in ((r.summary or {}).get("faults") or {}).get("injected", {})
                   and recovered(n, r.summary) for v, recs in records.items() if v.startswith(n) or v == "all"
                   for r in recs if r.ok) for n in FAULTS}
    checks["every fault type seen and recovered at least once"] = verdict_of(
        all(seen.values()) if measured("all") else None)
    everything = [r for recs in records.values() for r in recs]
    checks["no run ends in a traceback"] = verdict_of(all(r.ok for r in everything) if everything else None)
    checks["the ledger accounts for every item in every run"] = verdict_of(
        all(r.ok and (r.summary or {}).get("items_unaccounted") == 0 for r in everything) if everything else None)
    if measured("slip_10"):
        row = rows["slip_10"]
        checks["slips at 10 %: every one on the bench or in the box (with room for the fingers) picked up again"] = \
            verdict_of(all(_picked_every_slip(r.summary) for r in records["slip_10"] if r.ok))
        checks["slips at 10 %: fill >= 0.95 of the bound"] = verdict_of((row["fill_vs_bound"] or 0.0) >= 0.95)
    else:
        checks["slips at 10 %"] = verdict_of(None)
    if measured("clean", "frames_20"):
        clean, frames = rows["clean"], rows["frames_20"]
        checks["20 % dropped frames and holes: fill within 2 % of clean"] = verdict_of(
            (frames["fill_vs_bound"] or 0.0) >= (clean["fill_vs_bound"] or 0.0) - 0.02)
        checks["20 % dropped frames and holes: placement success within 2 % of clean"] = verdict_of(
            (frames["placement_success"] or 0.0) >= (clean["placement_success"] or 0.0) - 0.02)
    else:
        checks["20 % dropped frames and holes"] = verdict_of(None)
    return checks


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--variants", default=None, help="names separated by commas (default: all)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "faults")
    parser.add_argument("--address", default=None)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    import_ray()
    chosen = variants()
    if args.variants:
        unknown = set(args.variants.split(",")) - set(chosen)
        if unknown:
            parser.error(f"unknown variants {sorted(unknown)}; known: {', '.join(chosen)}")
        chosen = {k: v for k, v in chosen.items() if k in args.variants.split(",")}
    specs = list({spec.run_id: spec for spec in (RunSpec(tuple(sorted(keys.items())), seed) for keys in chosen.values()
                                                 for seed in range(args.seeds))}.values())  # slip_10 is slip_high
    records = run_tool_specs(specs, out=args.out, scenario=SCENARIO, tool="exp_faults", max_sim_s=MAX_SIM_S,
                             workers=args.workers, address=args.address, quiet=args.json)
    by_variant = {name: [r for r in records if dict(r.variant) == keys] for name, keys in chosen.items()}
    rows = {name: _row(name, recs) for name, recs in by_variant.items()}
    checks = acceptance(rows, by_variant)
    if args.json:
        print(json.dumps({"rows": list(rows.values()), "acceptance": checks}, indent=1, default=str))
    else:
        for r in rows.values():
            fill = "n/a" if r["fill_vs_bound"] is None else f"{r['fill_vs_bound']:.3f}"
            success = "n/a" if r["placement_success"] is None else f"{r['placement_success']:.3f}"
            times = ", ".join(f"{k} {v:.1f} s" for k, v in r["recovery_s"].items() if v)
            print(f"{r['variant']:>24}: {r['runs']} runs, fill/bound {fill}, placement success {success}, not in the "
                  f"box {r['not_in_box'] or 'none'}, unaccounted {r['unaccounted']}, injected {r['injected'] or 'none'}"
                  f", recovery {times or 'n/a'}, slips {r['slips']} ({r['slips_on_bench']} on the bench, "
                  f"{r['slips_in_box']} in the box, {r['slips_no_room']} of them without room, "
                  f"{r['slips_picked_again']} picked again), ends {r['ends']}"
                  + (f", ERRORS {r['errors']}" if r["errors"] else ""))
    return report_verdicts(checks, json_mode=args.json)


if __name__ == "__main__":
    sys.exit(main())
