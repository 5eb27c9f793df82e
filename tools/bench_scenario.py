#!/usr/bin/env python3
"""Whole-run cost and outcome of the three scenarios, each with and without the rerun recording, then
of the default box at random poses.

    python tools/bench_scenario.py [--json] [--seeds 8] [--repeats 2] [--scenarios autonomous collaborative busy_human]

Per scenario: wall time, sim time, real-time factor, the share of wall time in physics (mj_step), control
(state -> torque at 1 kHz), rendering (frames, their noise, the presence monitor's depth frames),
perception, strategy, the simulated co-worker and the rest (motions, FSM, gripper, belt, bookkeeping);
the wall time over the mj_step time and each part's cost per tick; then the same run recorded to an .rrd
file (``cobot-fill run --rrd``) and what the recording cost in wall time (its cost per tick too). The runs
are deterministic, so both do the same work (their reports are compared). Each is run ``--repeats`` times,
plain and recorded in turn, and the fastest of each counts: the machine's speed wanders by 10-20 % from one
run to the next (other work on the host only ever adds time), more than the recording costs; every wall
time is printed. Then ``--seeds`` runs of the autonomous scenario with the box at a random pose (the tests'
ranges), whether each meets the acceptance, and the mean cycle time over them.

Targets (printed with their verdicts): wall time over mj_step time <= 1.6 autonomous, <= 2.0
collaborative, the recording off; the recording costs at most 10 %; fill >= 95 % and 20/20 placements on
the default box; at every random pose 20/20, every placement a success and the whole run's torque within
Franka's limits, and a mean cycle time <= 12 s an item over them (300 items an hour); no contact with the
human in the collaborative scenario and the separation at least S_p at the arm's speed all along (ground
truth, ``safety.ssm_least_margin_m``); ISO/TS 15066's forces within limits in busy_human. Every target of the
list is printed, PASS, FAIL or NOT MEASURED (``cobot_fill.experiments.verdicts``), and in ``--json`` as
``targets`` (true, false, null); a scenario measured beyond the three adds its recording's checks. The
exit code is 0 only when every target passes: a miss, or a target whose runs were not made, gives 1. So
``--scenarios autonomous`` leaves collaborative's targets NOT MEASURED, and ``--seeds 0`` the random
poses', and exits 1: the full list is the default run.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from cobot_fill.cell import Cell, freeze_allocations
from cobot_fill.config import load_scenario
from cobot_fill.experiments.scenario_runs import run_scenario, with_random_box_pose
from cobot_fill.experiments.verdicts import Verdict, at_most, over_runs, report_verdicts
from cobot_fill.paths import scenes_dir
from cobot_fill.task.recording import record_task
from cobot_fill.task.report import RunReport, build_report


def timed_run(config, *, rrd: Path | None) -> tuple[RunReport, float]:
    """(report, wall time [s]) of one run, recorded to ``rrd`` when given (closing the recording counts)."""
    start = time.perf_counter()
    task = Cell(config)
    recording = record_task(task, path=rrd) if rrd is not None else None
    freeze_allocations()  # as the CLI does
    task.run(max_sim_s=1800.0)
    if recording is not None:
        recording.close()
    wall = time.perf_counter() - start
    return build_report(task), wall


#: Report fields that are measurements of the machine, not of the run.
WALL_FIELDS = {"wall_time_s", "real_time_factor", "wall_time_split_s"}


def outcome(report: RunReport) -> dict:
    """The report without its wall-time fields: what two runs of the same scenario must share."""
    return report.model_dump(mode="json", exclude=WALL_FIELDS)


def scenario_costs(name: str, workdir: Path, repeats: int = 2) -> dict:
    config = load_scenario(scenes_dir() / f"{name}.toml")
    rrd = workdir / f"{name}.rrd"
    plains, recordeds = [], []
    for _ in range(repeats):
        plains.append(timed_run(config, rrd=None))
        recordeds.append(timed_run(config, rrd=rrd))
    plain, wall_plain = min(plains, key=lambda run: run[1])
    recorded, wall_recorded = min(recordeds, key=lambda run: run[1])
    reference = outcome(plain)
    same = all(outcome(report) == reference for report, _ in plains + recordeds)
    split = plain.wall_time_split_s.model_dump()
    ticks = max(plain.torque_demand.ticks, 1)
    return {"scenario": name, "end_reason": plain.end_reason, "items_placed_robot": plain.items_placed_robot,
            "items_placed_human": plain.items_placed_human, "items_in_box": plain.items_in_box,
            "capacity": plain.capacity, "fill_ratio": plain.fill_ratio, "failures": plain.failures,
            "placement_success": plain.placement_success, "placements": len(plain.placements),
            "torque_within_limits": plain.torque_demand.within_limits,
            "pauses": plain.pauses.model_dump(), "reflexes": len(plain.reflexes),
            "peak_human_contact_force_n": plain.peak_human_contact_force_n,
            "safety_within_limits": plain.safety.within_limits,
            "ssm_least_margin_m": plain.safety.ssm_least_margin_m,
            "ssm_least_margin_at": plain.safety.ssm_least_margin_at,
            "human_contact_ticks": plain.human_contact_ticks,
            "sim_time_s": plain.sim_time_s, "wall_time_s": wall_plain,
            "wall_times_s": [wall for _, wall in plains],
            "real_time_factor": plain.sim_time_s / wall_plain,
            "cycle_time_mean_s": plain.cycle_time_s.mean,
            "wall_time_share": {k: v / plain.wall_time_s for k, v in split.items()},
            "wall_over_physics": plain.wall_time_s / split["physics"] if split["physics"] > 0 else None,
            "cost_per_tick_us": {**{k: 1e6 * v / ticks for k, v in split.items()},
                                 "recording": 1e6 * (wall_recorded - wall_plain) / ticks},
            "camera_renders": plain.camera_renders,
            "recorded": {"wall_time_s": wall_recorded, "real_time_factor": recorded.sim_time_s / wall_recorded,
                         "wall_times_s": [wall for _, wall in recordeds],
                         "same_outcome": same,
                         "rrd_mb": rrd.stat().st_size / 1e6,
                         "logging_cost": wall_recorded / wall_plain - 1.0}}


def summary(outcome) -> dict:
    r = outcome.report
    box = r.config.scene.box
    return {"seed": r.seed, "box_pose": [box.center_x_m, box.center_y_m, box.yaw_rad],
            "items_placed": r.items_placed_robot, "capacity": r.capacity, "fill_ratio": r.fill_ratio,
            "placement_success": r.placement_success, "placements": len(r.placements),
            "torque_within_limits": r.torque_demand.within_limits, "verdicts": outcome.verdicts(),
            "failures": r.failures,
            "end_reason": r.end_reason, "acceptable": outcome.acceptable(), "sim_time_s": r.sim_time_s,
            "wall_time_s": r.wall_time_s, "real_time_factor": r.real_time_factor,
            "cycle_time_mean_s": r.cycle_time_s.mean}


def _seconds(value: float | None, fmt: str = ".1f") -> str:
    return "n/a" if value is None else f"{value:{fmt}} s"


def random_pose_run(seed: int) -> dict:
    """The :func:`summary` of the autonomous scenario with the box at the random pose of ``seed``."""
    config = load_scenario(scenes_dir() / "autonomous.toml")
    return summary(run_scenario(with_random_box_pose(config, seed)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--seeds", type=int, default=8, help="random box poses of the autonomous scenario")
    parser.add_argument("--repeats", type=int, default=2, help="runs of each scenario, plain and recorded")
    parser.add_argument("--scenarios", nargs="*", default=["autonomous", "collaborative", "busy_human"])
    args = parser.parse_args(argv)
    result = {"scenarios": [], "random_poses": []}
    with tempfile.TemporaryDirectory() as workdir:
        for name in args.scenarios:
            costs = scenario_costs(name, Path(workdir), args.repeats)
            result["scenarios"].append(costs)
            if not args.json:
                c, rec = costs, costs["recorded"]
                print(f"{name}: {c['items_in_box']}/{c['capacity']} in the box (robot {c['items_placed_robot']}, "
                      f"human {c['items_placed_human']}), placements {c['placement_success']}/{c['placements']} "
                      f"succeeded, torque within limits {c['torque_within_limits']}, failures {c['failures']}, "
                      f"end: {c['end_reason']}; pauses {c['pauses']['count']}, reflexes {c['reflexes']}, "
                      f"peak human contact {c['peak_human_contact_force_n']} ({c['human_contact_ticks']} ticks)")
                print(f"  cycle time {c['cycle_time_mean_s']:.1f} s per item")
                walls = ", ".join(f"{w:.1f}" for w in c["wall_times_s"])
                print(f"  sim {c['sim_time_s']:.1f} s in {c['wall_time_s']:.1f} s wall (runs: {walls}): RTF "
                      f"{c['real_time_factor']:.2f}; {c['camera_renders']} renders")
                print("  wall time share: " + ", ".join(f"{k} {v:.1%}" for k, v in c["wall_time_share"].items()))
                if c["ssm_least_margin_m"] is not None:
                    at = c["ssm_least_margin_at"]
                    print(f"  least separation - S_p (ground truth): {c['ssm_least_margin_m']:+.3f} m "
                          f"(t = {at[0]:.1f} s, S {at[1]:.3f} m at {at[2]:.2f} m/s)")
                print(f"  wall / mj_step {c['wall_over_physics']:.2f}; per tick: "
                      + ", ".join(f"{k} {v:.1f} us" for k, v in c["cost_per_tick_us"].items()))
                walls = ", ".join(f"{w:.1f}" for w in rec["wall_times_s"])
                print(f"  recorded: {rec['wall_time_s']:.1f} s wall (runs: {walls}; RTF "
                      f"{rec['real_time_factor']:.2f}), logging cost {rec['logging_cost']:+.1%} (target <= 10 %), "
                      f"{rec['rrd_mb']:.1f} MB, same outcome {rec['same_outcome']}", flush=True)
    for seed in range(args.seeds):
        result["random_poses"].append(random_pose_run(seed))
        if not args.json:
            s = result["random_poses"][-1]
            print(f"  autonomous, random box pose, seed {seed}: {s['items_placed']}/{s['capacity']} fill "
                  f"{s['fill_ratio']:.2f} placements {s['placement_success']}/{s['items_placed']} "
                  f"failures {s['failures']}, cycle {_seconds(s['cycle_time_mean_s'])} -> "
                  f"{'ok' if s['acceptable'] else 'NOT ACCEPTABLE'} (RTF {s['real_time_factor']:.1f})", flush=True)
    poses = result["random_poses"]
    result["random_poses_acceptable"] = sum(p["acceptable"] for p in poses)
    cycles = [p["cycle_time_mean_s"] for p in poses if p["cycle_time_mean_s"] is not None]
    result["random_poses_cycle_time_mean_s"] = sum(cycles) / len(cycles) if cycles else None
    result["targets"] = targets(result)
    if args.json:
        print(json.dumps(result, indent=2))
    elif poses:
        print(f"random box poses: {result['random_poses_acceptable']}/{len(poses)} acceptable, mean cycle time "
              f"{_seconds(result['random_poses_cycle_time_mean_s'], '.2f')} per item")
    return report_verdicts(result["targets"], json_mode=args.json)


#: Targets of a run's wall time over its mj_step time (the recording off), per scenario.
PHYSICS_RATIO_TARGETS = {"autonomous": 1.6, "collaborative": 2.0}
#: Scenarios whose checks are listed (NOT MEASURED when not run).
LISTED = (*PHYSICS_RATIO_TARGETS, "busy_human")
#: The mean cycle time the random poses must keep to [s]: 300 items an hour.
CYCLE_TARGET_S = 12.0


def targets(result: dict) -> dict[str, Verdict]:
    """The speed issue's checks, every one whatever this run measured: True PASS, False FAIL, None NOT
    MEASURED (the scenario was not run, or no random pose); a scenario beyond :data:`RTF_TARGETS` adds its
    recording's checks."""
    costs = {c["scenario"]: c for c in result["scenarios"]}
    checks: dict[str, Verdict] = {}
    for name in [*LISTED, *(n for n in costs if n not in LISTED)]:
        c = costs.get(name)
        if name in PHYSICS_RATIO_TARGETS:
            target = PHYSICS_RATIO_TARGETS[name]
            checks[f"{name}: wall time / mj_step time <= {target:g}"] = None if c is None else at_most(
                c["wall_over_physics"], target)
        checks[f"{name}: recording costs <= 10 %"] = None if c is None else at_most(c["recorded"]["logging_cost"], 0.10)
        checks[f"{name}: every run's report the same, recorded or not"] = (
            None if c is None else bool(c["recorded"]["same_outcome"]))
        if name == "autonomous":
            checks["autonomous: fill >= 95 %, 20/20 placements"] = None if c is None else (
                c["fill_ratio"] >= 0.95 and c["placement_success"] == c["placements"] == 20)
        if name == "collaborative":
            checks["collaborative: no contact with the human"] = None if c is None else c["human_contact_ticks"] == 0
            checks["collaborative: separation >= S_p at the arm's speed all along (ground truth)"] = (
                None if c is None else c["ssm_least_margin_m"] is None or c["ssm_least_margin_m"] >= 0.0)
        if name == "busy_human":
            checks["busy_human: ISO/TS 15066 forces within limits"] = None if c is None else c["safety_within_limits"]
    poses = result["random_poses"]
    checks["random poses: 20/20, every placement a success, at every pose"] = over_runs(
        poses, lambda p: p["items_placed"] == p["capacity"] == 20 and p["placement_success"] == p["placements"] == 20)
    checks["random poses: the whole run's torque within Franka's limits, at every pose"] = over_runs(
        poses, lambda p: p["torque_within_limits"])
    checks[f"random poses: mean cycle time <= {CYCLE_TARGET_S:g} s"] = at_most(
        result["random_poses_cycle_time_mean_s"], CYCLE_TARGET_S)
    return checks


if __name__ == "__main__":
    sys.exit(main())
