"""Fast free motions within Franka's limits (``docs/motions.md``): Ruckig timed by the joints along the path,
the law's feed-forward, the guarded slide."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from cobot_fill import franka
from cobot_fill.cell import new_runner
from cobot_fill.config import parse_scenario
from cobot_fill.planning import PointToPointMotion, RuckigPointToPoint
from cobot_fill.planning.joint_path import JointLimits, progress_limits
from cobot_fill.planning.ruckig_profile import CartesianLimits
from cobot_fill.task.slide import guarded_slide_m

#: Far from the ready pose, across the base's axis: at 1.5 m/s of TCP speed joint 2 would turn faster than
#: its 2.175 rad/s (the path's own q' is 1.9 rad per unit of progress, 0.49 m long).
FAR = np.array([0.0, 0.45, -0.2])


def _cell(**planning):
    return parse_scenario({"scene": {"items": {"count": 0}}, "planning": planning})


def _joint_rates(motion: RuckigPointToPoint, path: np.ndarray) -> tuple[np.ndarray, ...]:
    """The joints' velocity, acceleration and jerk over the motion's timing [rad/s, /s^2, /s^3], q(s) from
    the joint path interpolated at the progress s(t), per millisecond."""
    dt = 1e-3
    times = np.arange(0.0, motion.duration_s + dt, dt)
    s = np.array([motion.progress(t)[0] for t in times])
    q = CubicSpline(np.linspace(0.0, 1.0, len(path)), path)(s)  # smooth between the solved poses
    velocity = np.gradient(q, dt, axis=0)
    acceleration = np.gradient(velocity, dt, axis=0)
    return velocity, acceleration, np.gradient(acceleration, dt, axis=0)


def test_ruckig_keeps_every_joint_within_its_limits_and_the_cartesian_limits_alone_do_not():
    """The same 49 cm at 1.5 m/s: timed by the joints along the path, the joints' velocity stays within 0.9
    of Franka's (``planning.joint_limit_fraction``) all the way and acceleration within the limit; timed by the
    Cartesian limits alone, joint 2 would be asked for more than its 2.175 rad/s."""
    config = _cell()
    runner = new_runner(config)
    start = runner.target
    kinematics = runner.kinematics
    path = kinematics.joint_path(kinematics.dynamics.arm_q, start.position, start.rotation, start.position + FAR,
                                 start.rotation)
    c = config.planning
    limits = CartesianLimits(c.max_speed_m_per_s, c.max_acceleration_m_per_s2, c.max_jerk_m_per_s3,
                             c.max_angular_speed_rad_per_s, c.max_acceleration_m_per_s2, c.max_jerk_m_per_s3)
    joints = JointLimits.franka(c.joint_limit_fraction)
    timed = RuckigPointToPoint(start.position, start.rotation, start.position + FAR, start.rotation, limits,
                               joint_path=path, joint_limits=joints)
    velocity, acceleration, _ = _joint_rates(timed, path)
    assert np.all(np.abs(velocity).max(axis=0) <= joints.velocity * 1.01)
    assert np.all(np.abs(acceleration).max(axis=0) <= franka.DDQ_MAX)
    assert np.max(np.abs(velocity).max(axis=0) / joints.velocity) > 0.5  # not crawling
    cartesian_only = RuckigPointToPoint(start.position, start.rotation, start.position + FAR, start.rotation, limits)
    velocity, _, _ = _joint_rates(cartesian_only, path)
    assert np.any(np.abs(velocity).max(axis=0) > franka.DQ_MAX)
    assert cartesian_only.duration_s < timed.duration_s
    assert timed.progress_bounds[0] < cartesian_only.progress_bounds[0]  # a joint's limit is the bound


def test_the_progress_limits_fail_on_a_path_that_no_rate_can_keep_within_them():
    """A path whose joints jump (a singular stretch) leaves no positive rate: the planner says so."""
    path = np.zeros((41, franka.N_JOINTS))
    path[20:, 0] = 1e9
    with pytest.raises(ValueError, match="no progress rate"):
        progress_limits(path, JointLimits(np.zeros(7) - 1.0, franka.DDQ_MAX, franka.DDDQ_MAX))


@pytest.mark.parametrize("feedforward", [True, False])
def test_the_fast_motion_follows_its_target_with_the_feedforward(feedforward):
    """In closed loop, at the defaults: the measured joints within Franka's velocity limits, the law's torque
    and torque rate within Franka's; with the feed-forward the TCP keeps within 4 mm of its target all the
    way and arrives within 2 mm; without it, it lags by more than 5 mm (the centripetal dJ/dt dq alone)."""
    config = parse_scenario({"scene": {"items": {"count": 0}}, "controller": {"acceleration_feedforward": feedforward}})
    runner = new_runner(config)
    start = runner.target
    world = runner.world
    goal = start.position + FAR
    errors, joint_ratio = [], 0.0

    def watch():
        nonlocal joint_ratio
        errors.append(float(np.linalg.norm(runner.target.position - runner.controller.dynamics.tcp_position)))
        joint_ratio = max(joint_ratio, float(np.max(np.abs(world.robot.read_state().dq) / franka.DQ_MAX)))

    motion = PointToPointMotion(goal, start.rotation, config.planning)
    runner.execute(motion, on_tick=watch)
    # Done, the runner keeps nothing of it: a motion kept alive till exit has nanobind print its Ruckig
    # trajectory as leaked.
    kept = [value for value in vars(runner).values() for part in (value, *(value if isinstance(value, tuple) else ()))
            if part is motion]
    assert not kept
    assert joint_ratio < 1.0
    demand = runner.controller.impedance.demand
    assert demand.within_limits and demand.peak_rate_ratio.max() < 0.8
    if feedforward:
        assert max(errors) < 0.004 and np.linalg.norm(world.tcp_pose()[0] - goal) < 0.002
    else:
        assert max(errors) > 0.005


def test_the_guarded_slide_goes_fast_until_each_axis_is_the_guard_short_of_its_contact():
    """A diagonal slide in the box's frame: fast until the nearer axis is 2 cm short of its contact; a slide
    that starts within the guard, or that moves away from the contact, has no fast part."""
    axes = np.eye(3)
    u = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
    tcp = np.zeros(3)
    expected = np.array([0.06, 0.10, 0.0])  # x meets its contact first: 6 cm on, 4 cm past the guard
    fast = guarded_slide_m(tcp, expected, u, axes, 0.02)
    assert fast == pytest.approx(0.04 * np.sqrt(2.0))
    assert (expected - (tcp + fast * u))[0] == pytest.approx(0.02)
    assert guarded_slide_m(tcp, np.array([0.015, 0.10, 0.0]), u, axes, 0.02) == 0.0
    assert guarded_slide_m(tcp, -expected, u, axes, 0.02) == 0.0
    turned = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # the box at 90 degrees
    assert guarded_slide_m(tcp, turned @ expected, turned @ u, turned, 0.02) == pytest.approx(fast)
