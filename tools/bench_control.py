#!/usr/bin/env python3
"""Benchmark of the 1 kHz control loop (a script, not a test).

Prints, over >= 10^4 ticks of closed-loop control with the fingertips pressing on the bench (contacts
active): the controller tick (read state -> torque) median and p99 [us], the command (saturation and
write) median [us], ``mj_step`` median and p99 [us], and the closed-loop real-time factor of 10 s of sim.

    python tools/bench_control.py [--json] [--seconds 10]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import mujoco
import numpy as np

from cobot_fill.config import parse_scenario
from cobot_fill.planning import PointToPoint
from cobot_fill.task import CellRunner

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.add_argument("--seconds", type=float, default=10.0, help="sim seconds of pressing to time (default 10)")
    args = parser.parse_args()

    config = parse_scenario({})  # the default cell, items on the belt included
    runner = CellRunner(config)
    press_on_bench(runner)
    world, controller, target = runner.world, runner.controller, runner.target
    robot, model, data = world.robot, world.model, world.data
    n = int(round(args.seconds / world.timestep_s))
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
    result = {
        "ticks": n,
        "controller_tick_median_us": float(np.median(tick_us)),
        "controller_tick_p99_us": float(np.percentile(tick_us, 99)),
        "command_median_us": float(np.median(command_us)),
        "mj_step_median_us": float(np.median(step_us)),
        "mj_step_p99_us": float(np.percentile(step_us, 99)),
        "closed_loop_real_time_factor": float(n * world.timestep_s / wall),
        "contacts_mean": float(contacts.mean()),
        "pressing_force_z_n": float(force[2]),
        "machine": f"{platform.machine()}, {platform.python_implementation()} {platform.python_version()}",
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"control loop benchmark: {n} ticks, fingertips pressing on the bench "
          f"(F_z = {result['pressing_force_z_n']:.1f} N, {result['contacts_mean']:.1f} contacts)")
    print(f"  controller tick (read state -> torque)  median {result['controller_tick_median_us']:6.1f} us   "
          f"p99 {result['controller_tick_p99_us']:6.1f} us   (targets 40 / 100)")
    print(f"  torque command (saturate, write)        median {result['command_median_us']:6.1f} us")
    print(f"  mj_step                                 median {result['mj_step_median_us']:6.1f} us   "
          f"p99 {result['mj_step_p99_us']:6.1f} us")
    print(f"  closed-loop real-time factor            {result['closed_loop_real_time_factor']:6.1f}        (target 10)")


if __name__ == "__main__":
    main()
