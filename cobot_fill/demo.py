"""``cobot-fill demo``: the arm follows a few Cartesian waypoints under impedance control and reports
tracking error, what the impedance law asked of the torque limits, and timing."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np
import pinocchio as pin

from cobot_fill.cell import new_runner
from cobot_fill.config.models import ScenarioConfig
from cobot_fill.planning import PointToPoint
from cobot_fill.task import TickRecord

#: Waypoints as (offset from the start TCP position [m], rotation about z of R from the start [rad]).
DEFAULT_WAYPOINTS: tuple[tuple[tuple[float, float, float], float], ...] = (
    ((0.15, -0.15, -0.12), 0.0),
    ((0.15, 0.15, -0.12), 0.5),
    ((0.05, 0.15, -0.22), 0.5),
    ((0.0, 0.0, 0.0), 0.0),
)


@dataclass(frozen=True)
class DemoResult:
    """Tracking error [m] along the path and at each waypoint after settling, and timing."""

    waypoints: int
    sim_time_s: float
    wall_time_s: float
    real_time_factor: float
    controller_tick_mean_us: float
    path_error_rms_m: float
    path_error_max_m: float
    waypoint_errors_m: tuple[float, ...]
    orientation_error_max_rad: float
    torque_demand_peak_ratio: float
    """Largest |tau_law| / tau_max over the joints and ticks (the law's torque before saturation)."""
    torque_demand_rate_peak_ratio: float
    """Largest change the law asked for per tick / the rate limit's 1 N m."""
    torque_limited_ticks: int
    """Ticks where the law asked for more torque or a faster change than the limits allow."""
    min_joint_limit_margin_rad: float


def run_demo(config: ScenarioConfig, *, speed_m_per_s: float = 0.25, settle_s: float = 0.5,
             waypoints=DEFAULT_WAYPOINTS) -> DemoResult:
    """Run the waypoint tour and measure it (sim time; wall time only for the timing figures)."""
    runner = new_runner(config)
    start_position = runner.target.position.copy()
    start_rotation = runner.target.rotation.copy()
    record: list[TickRecord] = []
    waypoint_errors = []
    orientation_error_max = 0.0
    margin = runner.world.joint_limit_margin()
    wall_start = time.perf_counter()
    position, rotation = start_position, start_rotation
    for offset, yaw in waypoints:
        goal_position = start_position + np.asarray(offset)
        goal_rotation = pin.exp3(np.array([0.0, 0.0, yaw])) @ start_rotation
        motion = PointToPoint.between(position, rotation, goal_position, goal_rotation,
                                      max_speed_m_per_s=speed_m_per_s)
        runner.run(motion.sample, motion.duration_s, record=record)
        runner.hold(settle_s)
        tcp_position, tcp_rotation = runner.world.tcp_pose()
        waypoint_errors.append(float(np.linalg.norm(tcp_position - goal_position)))
        orientation_error_max = max(orientation_error_max,
                                    float(np.linalg.norm(pin.log3(goal_rotation @ tcp_rotation.T))))
        margin = min(margin, runner.world.joint_limit_margin())
        position, rotation = goal_position, goal_rotation
    wall = time.perf_counter() - wall_start
    errors = np.array([np.linalg.norm(r.desired_position - r.measured_position) for r in record])
    sim_time = runner.world.time_s
    demand = runner.controller.impedance.demand
    return DemoResult(
        waypoints=len(waypoints),
        sim_time_s=sim_time,
        wall_time_s=wall,
        real_time_factor=sim_time / wall,
        controller_tick_mean_us=1e6 * runner.controller_time_s / runner.ticks,
        path_error_rms_m=float(np.sqrt(np.mean(errors**2))),
        path_error_max_m=float(errors.max()),
        waypoint_errors_m=tuple(waypoint_errors),
        orientation_error_max_rad=orientation_error_max,
        torque_demand_peak_ratio=float(demand.peak_ratio.max()),
        torque_demand_rate_peak_ratio=float(demand.peak_rate_ratio.max()),
        torque_limited_ticks=demand.ticks_over_limit + demand.ticks_over_rate_limit,
        min_joint_limit_margin_rad=margin,
    )


def format_result(result: DemoResult) -> str:
    """A short human-readable table."""
    d = asdict(result)
    lines = ["cobot-fill demo: Cartesian waypoints under impedance control"]
    lines.append(f"  waypoints                 {d['waypoints']}")
    lines.append(f"  sim time                  {d['sim_time_s']:.2f} s")
    lines.append(f"  wall time                 {d['wall_time_s']:.2f} s  "
                 f"(real-time factor {d['real_time_factor']:.1f})")
    lines.append(f"  controller tick (mean)    {d['controller_tick_mean_us']:.1f} us")
    lines.append(f"  path tracking error       rms {1e3 * d['path_error_rms_m']:.1f} mm, "
                 f"max {1e3 * d['path_error_max_m']:.1f} mm")
    lines.append("  error at waypoints        " + ", ".join(f"{1e3 * e:.2f} mm" for e in d["waypoint_errors_m"]))
    lines.append(f"  orientation error (max)   {np.degrees(d['orientation_error_max_rad']):.3f} deg")
    lines.append(f"  torque demand (peak)      {d['torque_demand_peak_ratio']:.2f} of the limit, rate "
                 f"{d['torque_demand_rate_peak_ratio']:.2f} of the limit; {d['torque_limited_ticks']} ticks over")
    lines.append(f"  joint-limit margin (min)  {d['min_joint_limit_margin_rad']:.3f} rad")
    return "\n".join(lines)
