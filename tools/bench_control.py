#!/usr/bin/env python3
"""Benchmark of the 1 kHz control loop (a script, not a test).

Prints, over >= 10^4 ticks of closed-loop control with the fingertips pressing on the bench (contacts
active): the controller tick (read state -> torque) median and p99 [us] beside a bare
``pin.computeAllTerms`` on our model in the same run (the issue's yardstick: tick <= 6x, p99 <= 3x the
median), what each part of a tick costs (best of 5 x 2e4 calls), the command (saturation and write)
median [us], ``mj_step`` median and p99 [us], and the closed-loop real-time factor of 10 s of sim.
Then the stiffness adaptation's cost per tick while it filters (eq. 9) and per direction change (eq. 8),
and the closed-loop real-time factor of a slide with contact: an item picked from the bench, put down
in the box and slid against its wall with the adaptive stiffness (10 N threshold).

    python tools/bench_control.py [--json] [--seconds 10]

Targets (printed with their verdicts, PASS, FAIL or NOT MEASURED, and in ``--json`` as ``targets``: true,
false, null): the controller tick's p99 <= 3 x its median and its median <= 6 x a bare
``pin.computeAllTerms``'s; the closed-loop real-time factor >= 20; the stiffness adaptation's update
(eq. 9) median <= 10 us; the slide with contact's real-time factor >= 15 (NOT MEASURED when its setup, the
pick, fails). The exit code is 0 only when every target passes, 1 on a miss or a target not measured.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
import timeit

import mujoco
import numpy as np
import pinocchio as pin

from cobot_fill.cell import freeze_allocations, new_runner
from cobot_fill.config import parse_scenario
from cobot_fill.control.stiffness import StiffnessAdapter
from cobot_fill.experiments.verdicts import Verdict, at_least, at_most, report_verdicts
from cobot_fill.planning import PointToPoint, contact_motion_from_config
from cobot_fill.task.primitives import lower_to_surface, move_to, pick, tcp_height_above_item_bottom
from cobot_fill.task.runner import CellRunner

PRESS_XY = (0.45, -0.18)


def press_on_bench(runner: CellRunner) -> None:
    """Bring the fingertips 2 cm 'into' the bench (target below the surface), untimed."""
    start = runner.target
    above = np.array([*PRESS_XY, 0.1])
    goal = np.array([*PRESS_XY, 0.01 - 0.02])
    move = PointToPoint.between(start.position, start.rotation, above, start.rotation)
    runner.run(move.sample, move.duration_s + 0.2)
    down = PointToPoint.between(above, start.rotation, goal, start.rotation, max_speed_m_per_s=0.05)
    runner.run(down.sample, down.duration_s + 1.0)


def adaptation_cost(ticks: int = 20_000) -> tuple[float, float, float]:
    """(median, p99) of one filtered update and the median of a direction change [us]."""
    config = parse_scenario({}).controller
    adapter = StiffnessAdapter(config, dt_s=0.001)
    rng = np.random.default_rng(0)
    updates = np.empty(ticks)
    changes = []
    clock = time.perf_counter
    for k in range(ticks):
        if k % 2000 == 0:  # a new direction long before the filter converges (5000 ticks)
            direction = rng.normal(size=3)
            t0 = clock()
            adapter.set_motion_direction(direction)
            changes.append(clock() - t0)
        t0 = clock()
        adapter.update()
        updates[k] = clock() - t0
    return 1e6 * float(np.median(updates)), 1e6 * float(np.percentile(updates, 99)), 1e6 * float(np.median(changes))


def slide_real_time_factor() -> tuple[float | None, float, str]:
    """(real-time factor, sim seconds) of the slide phase, and how the slide ended; (None, 0, why) when the
    setup's pick fails."""
    config = parse_scenario({"scene": {"items": {"count": 1}}})
    runner = new_runner(config)
    freeze_allocations()
    world = runner.world
    h = config.scene.items.height_m
    world.set_free_body_pose("item_0", [*PRESS_XY, h / 2])
    picked = pick(runner, np.array([*PRESS_XY, h / 2]), runner.target.rotation, item_width_m=0.06, item_height_m=h)
    if not picked.ok:
        return None, 0.0, f"not measured: the setup's pick failed ({picked.cause})"
    origin, rotation = world.site_pose("box_frame")
    above = 0.05 + tcp_height_above_item_bottom(h, config.gripper.grasp_depth_m)
    move_to(runner, origin + rotation @ [0.15, 0.12, above])
    lower_to_surface(runner)
    slide = contact_motion_from_config(rotation @ [-1.0, 0.0, 0.0], config.planning,
                                       threshold_n=config.planning.slide_threshold_n, adapt_stiffness=True)
    sim_start, wall_start = world.time_s, time.perf_counter()
    event = runner.execute(slide)
    runner.hold(1.0)  # and keep pressing against the wall
    sim = world.time_s - sim_start
    return sim / (time.perf_counter() - wall_start), sim, f"{event.outcome.value} {event.contact_axes}"


def compute_all_terms_cost(runner: CellRunner, ticks: int = 20_000) -> tuple[float, float]:
    """(median, p99) [us] of a bare ``pin.computeAllTerms`` on our model at the arm's current state: the
    yardstick of the controller tick."""
    dynamics = runner.controller.dynamics
    model, data = dynamics.model, dynamics.model.createData()
    q, v = dynamics._q.copy(), dynamics._v.copy()
    times = np.empty(ticks)
    clock = time.perf_counter
    for k in range(ticks):
        t0 = clock()
        pin.computeAllTerms(model, data, q, v)
        times[k] = clock() - t0
    return 1e6 * float(np.median(times)), 1e6 * float(np.percentile(times, 99))


def tick_breakdown(runner: CellRunner, number: int = 20_000) -> dict[str, float]:
    """What one controller tick spends where [us]: the best of 5 x ``number`` calls of each part at the
    arm's current state, with the stiffness filtering (eq. 9) as during a motion's first seconds."""
    loop, robot, target = runner.controller, runner.world.robot, runner.target
    dynamics, observer = loop.dynamics, loop.observer
    state = robot.read_state()
    q, dq, tau = state.q, state.dq, state.tau_measured
    loop.stiffness.set_motion_direction(np.array([1.0, 0.0, 0.0]))
    terms = observer.terms(dynamics, dq)
    u = np.array([[1.0], [0.0], [0.0]])
    parts = {
        "read_state": lambda: robot.read_state(),
        "dynamics_update": lambda: dynamics.update(q, dq, coriolis_matrix=True),
        "pinocchio_computeAllTerms_and_coriolis": lambda: (pin.computeAllTerms(dynamics.model, dynamics.data,
                                                                                dynamics._q, dynamics._v),
                                                            pin.computeCoriolisMatrix(dynamics.model, dynamics.data,
                                                                                      dynamics._q, dynamics._v)),
        "observers_two": lambda: (observer.update(dynamics, dq, tau, terms=observer.terms(dynamics, dq)),
                                  loop.reflex_observer.update(dynamics, dq, tau, terms=terms)),
        "stiffness_update": lambda: loop.impedance.use_gains(*loop.stiffness.update()),
        "impedance_law_and_limits": lambda: loop.impedance.compute(q, dq, target),
        "controller_tick": lambda: loop.tick(q, dq, tau, target),
        "reflex_level_with_u": lambda: loop.reflex_level(u, 40.0),
        "external_wrench": lambda: observer.external_wrench(dynamics),  # the solve (the loop caches it a tick)
    }
    out = {}
    for name, call in parts.items():
        loop.stiffness.set_motion_direction(np.array([1.0, 0.0, 0.0]))
        out[name] = 1e6 * min(timeit.repeat(call, number=number, repeat=5)) / number
    dynamics.update(q, dq, coriolis_matrix=True)
    return out


def measure(seconds: float) -> dict:
    """The benchmark's figures (the keys of ``--json``) over ``seconds`` of sim time pressing on the bench."""
    config = parse_scenario({})  # the default cell, items on the belt included
    runner = new_runner(config)
    freeze_allocations()
    press_on_bench(runner)
    world, controller, target = runner.world, runner.controller, runner.target
    robot, model, data = world.robot, world.model, world.data
    n = int(round(seconds / world.timestep_s))
    tick_us = np.empty(n)
    command_us = np.empty(n)
    step_us = np.empty(n)
    contacts = np.empty(n)
    clock = time.perf_counter
    wall_start = clock()
    for k in range(n):
        t0 = clock()
        state = robot.read_state()
        tau = controller.tick(state.q, state.dq, state.tau_measured, target)
        t1 = clock()
        robot.command_torque(tau)
        world.gripper.apply()
        t2 = clock()
        mujoco.mj_step(model, data)
        t3 = clock()
        tick_us[k], command_us[k], step_us[k] = (t1 - t0) * 1e6, (t2 - t1) * 1e6, (t3 - t2) * 1e6
        contacts[k] = data.ncon
    wall = clock() - wall_start
    force = controller.external_wrench()
    terms_median, terms_p99 = compute_all_terms_cost(runner)
    breakdown = tick_breakdown(runner)
    adapt_median, adapt_p99, adapt_change = adaptation_cost()
    slide_rtf, slide_sim, slide_end = slide_real_time_factor()
    return {
        "ticks": n,
        "controller_tick_median_us": float(np.median(tick_us)),
        "controller_tick_p99_us": float(np.percentile(tick_us, 99)),
        "compute_all_terms_median_us": terms_median,
        "compute_all_terms_p99_us": terms_p99,
        "tick_over_compute_all_terms": float(np.median(tick_us)) / terms_median,
        "tick_p99_over_median": float(np.percentile(tick_us, 99) / np.median(tick_us)),
        "command_median_us": float(np.median(command_us)),
        "mj_step_median_us": float(np.median(step_us)),
        "mj_step_p99_us": float(np.percentile(step_us, 99)),
        "closed_loop_real_time_factor": float(n * world.timestep_s / wall),
        "contacts_mean": float(contacts.mean()),
        "pressing_force_z_n": float(force[2]),
        "adaptation_update_median_us": adapt_median,
        "adaptation_update_p99_us": adapt_p99,
        "adaptation_direction_change_median_us": adapt_change,
        "slide_real_time_factor": slide_rtf,
        "slide_sim_s": slide_sim,
        "slide_outcome": slide_end,
        "tick_breakdown_us": breakdown,
        "machine": f"{platform.machine()}, {platform.python_implementation()} {platform.python_version()}",
    }


def targets(result: dict) -> dict[str, Verdict]:
    """The control issue's checks over :func:`measure`'s figures: True PASS, False FAIL, None NOT MEASURED (a
    figure missing or NaN)."""
    return {
        "controller tick: p99 <= 3 x its median": at_most(result.get("tick_p99_over_median"), 3.0),
        "controller tick: median <= 6 x a bare computeAllTerms": at_most(result.get("tick_over_compute_all_terms"),
                                                                         6.0),
        "closed-loop real-time factor >= 20": at_least(result.get("closed_loop_real_time_factor"), 20.0),
        "stiffness adaptation update (eq. 9): median <= 10 us": at_most(result.get("adaptation_update_median_us"),
                                                                        10.0),
        "slide with contact: real-time factor >= 15": at_least(result.get("slide_real_time_factor"), 15.0),
    }


def _f(value: float | None, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.add_argument("--seconds", type=float, default=10.0, help="sim seconds of pressing to time (default 10)")
    args = parser.parse_args(argv)
    result = measure(args.seconds)
    result["targets"] = targets(result)
    if args.json:
        print(json.dumps(result, indent=2))
        return report_verdicts(result["targets"], json_mode=True)
    n, breakdown = result["ticks"], result["tick_breakdown_us"]
    terms_median, terms_p99 = result["compute_all_terms_median_us"], result["compute_all_terms_p99_us"]
    adapt_median, adapt_p99 = result["adaptation_update_median_us"], result["adaptation_update_p99_us"]
    adapt_change = result["adaptation_direction_change_median_us"]
    slide_rtf, slide_sim, slide_end = result["slide_real_time_factor"], result["slide_sim_s"], result["slide_outcome"]
    print(f"control loop benchmark: {n} ticks, fingertips pressing on the bench "
          f"(F_z = {result['pressing_force_z_n']:.1f} N, {result['contacts_mean']:.1f} contacts)")
    print(f"  controller tick (read state -> torque)  median {result['controller_tick_median_us']:6.1f} us   "
          f"p99 {result['controller_tick_p99_us']:6.1f} us   (p99 / median {result['tick_p99_over_median']:.1f}, "
          f"target 3)")
    print(f"  bare pin.computeAllTerms, our model     median {terms_median:6.1f} us   p99 {terms_p99:6.1f} us   "
          f"(tick / computeAllTerms {result['tick_over_compute_all_terms']:.1f}, target 6)")
    print("  per part (best of 5 x 2e4 calls) [us]: " + ", ".join(f"{k} {v:.1f}" for k, v in breakdown.items()))
    print(f"  torque command (saturate, write)        median {result['command_median_us']:6.1f} us")
    print(f"  mj_step                                 median {result['mj_step_median_us']:6.1f} us   "
          f"p99 {result['mj_step_p99_us']:6.1f} us")
    print(f"  closed-loop real-time factor            {result['closed_loop_real_time_factor']:6.1f}        (target 20)")
    print(f"  stiffness adaptation update (eq. 9)     median {adapt_median:6.1f} us   p99 {adapt_p99:6.1f} us"
          f"   (target 10)")
    print(f"  stiffness direction change (eq. 8)      median {adapt_change:6.1f} us   (once per change)")
    print(f"  slide with contact: real-time factor    {_f(slide_rtf, '6.1f')}        over {slide_sim:.1f} s of sim, "
          f"{slide_end} (target 15)")
    return report_verdicts(result["targets"], json_mode=False)


if __name__ == "__main__":
    sys.exit(main())
