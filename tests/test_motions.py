"""Point-to-point (quintic and Ruckig) and contact-detection motions, in closed loop, sim time."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from cobot_fill import franka
from cobot_fill.cell import new_runner
from cobot_fill.config import parse_scenario
from cobot_fill.planning import (
    CartesianLimits,
    ContactDetectionMotion,
    ContactSettings,
    MotionOutcome,
    PointToPoint,
    PointToPointMotion,
    RuckigPointToPoint,
    contact_motion_from_config,
    quintic_time_scaling,
)

PRESS_XY = (0.45, -0.18)


def empty_cell(**planning):
    return parse_scenario({"scene": {"items": {"count": 0}}, "planning": planning})


@pytest.mark.parametrize("profile", ["quintic", "ruckig"])
def test_point_to_point_reaches_a_target_30_cm_away_within_limits(profile):
    """The quintic at the paper's 0.25 m/s; Ruckig at the defaults (1.5 m/s, within the joints' limits)."""
    config = empty_cell(profile=profile, **({"max_speed_m_per_s": 0.25} if profile == "quintic" else {}))
    runner = new_runner(config)
    start = runner.target
    goal = start.position + np.array([0.15, -0.2, -0.15]) * 0.3 / np.linalg.norm([0.15, -0.2, -0.15])
    world = runner.world
    speeds, joint_ratio = [], 0.0

    def watch():
        nonlocal joint_ratio
        speeds.append(float(np.linalg.norm(runner.controller.dynamics.tcp_jacobian[:3] @ world.robot.read_state().dq)))
        joint_ratio = max(joint_ratio, float(np.max(np.abs(world.robot.read_state().dq) / franka.DQ_MAX)))

    event = runner.execute(PointToPointMotion(goal, start.rotation, config.planning), on_tick=watch)
    runner.hold(0.3)
    assert event.outcome is MotionOutcome.REACHED
    assert event.travel_m == pytest.approx(0.3, abs=1e-6)
    assert np.linalg.norm(world.tcp_pose()[0] - goal) < 0.002
    assert max(speeds) <= 1.05 * config.planning.max_speed_m_per_s  # tracking adds a little
    assert max(speeds) <= franka.CARTESIAN_SPEED_MAX
    assert joint_ratio < 1.0


def test_the_compiled_quintic_sample_is_the_formula():
    """The quintic's sample (compiled) against p0 + s dp, exp3(s dr) R0 (Pinocchio's) and ds/dt (dp, dr): any
    turn, a turn of a micro-radian (the exponential's series), none, and past the end."""
    rng = np.random.default_rng(3)
    for k in range(300):
        r0 = pin.exp3(rng.normal(size=3))
        r1 = r0 if k % 3 == 0 else pin.exp3(rng.normal(size=3) * (1e-6 if k % 3 == 1 else 1.0)) @ r0
        motion = PointToPoint.between(rng.normal(size=3), r0, rng.normal(size=3), r1)
        for t in (0.0, rng.uniform(0.0, motion.duration_s), motion.duration_s, 2.0 * motion.duration_s):
            s, ds, _ = quintic_time_scaling(t / motion.duration_s)
            rate = ds / motion.duration_s if t < motion.duration_s else 0.0
            target = motion.sample(t)
            np.testing.assert_allclose(target.position, motion.start_position + s * motion._delta_p, rtol=0,
                                       atol=1e-14)
            np.testing.assert_allclose(target.rotation, pin.exp3(s * motion._delta_r) @ r0, rtol=0, atol=1e-14)
            np.testing.assert_allclose(target.twist, np.concatenate([motion._delta_p, motion._delta_r]) * rate,
                                       rtol=0, atol=1e-14)
    end = motion.sample(motion.duration_s)
    np.testing.assert_allclose(end.position, motion.goal_position, rtol=0, atol=1e-12)
    np.testing.assert_allclose(end.rotation, motion.goal_rotation, rtol=0, atol=1e-12)


def test_ruckig_profile_has_bounded_jerk_and_speed():
    limits = CartesianLimits(0.25, 1.0, 10.0, 1.0, 1.0, 10.0)
    rotation = np.diag([1.0, -1.0, -1.0])
    motion = RuckigPointToPoint(np.zeros(3), rotation, np.array([0.3, 0.1, -0.1]), rotation, limits)
    dt = 1e-3
    times = np.arange(0.0, motion.duration_s, dt)
    acceleration = np.array([motion.path_state(t)[2][0] for t in times])
    velocity = np.array([motion.path_state(t)[1][0] for t in times])
    jerk = np.diff(acceleration) / dt
    assert np.abs(jerk).max() <= 10.0 * 1.001
    assert np.abs(acceleration).max() <= 1.0 + 1e-9
    assert velocity.max() <= 0.25 + 1e-9
    end = motion.sample(motion.duration_s)
    np.testing.assert_allclose(end.position, [0.3, 0.1, -0.1], atol=1e-9)
    np.testing.assert_allclose(end.twist, 0.0, atol=1e-9)


def contact_force_along(world, direction) -> float:
    """Ground truth: the contact force the robot applies to the world, along ``direction`` [N]."""
    model, data = world.model, world.data
    robot = {model.body(n).id for n in ("left_finger", "right_finger", "hand")}
    total = np.zeros(3)
    for i in range(data.ncon):
        contact = data.contact[i]
        force = np.zeros(6)
        mujoco.mj_contactForce(model, data, i, force)
        on_geom2 = contact.frame.reshape(3, 3).T @ force[:3]
        if model.geom_bodyid[contact.geom1] in robot:
            total += on_geom2  # robot is geom1: it pushes geom2 with +force
        elif model.geom_bodyid[contact.geom2] in robot:
            total -= on_geom2
    return float(total @ direction)


def _press_on_the_bench(approach_m: float = 0.0):
    """From the TCP 8 cm over the bench (the fingertips 7 cm), contact-detection down; (config, event,
    log of (contact force on the bench [N], TCP height [m], TCP vertical speed [m/s]) per tick), all
    ground truth."""
    config = empty_cell()
    runner = new_runner(config)
    start = runner.target
    runner.execute(PointToPointMotion(np.array([*PRESS_XY, 0.08]), start.rotation, config.planning))
    down = np.array([0.0, 0.0, -1.0])
    motion = contact_motion_from_config(down, config.planning, threshold_n=config.planning.down_threshold_n,
                                        approach_m=approach_m)
    log = []

    def sample():
        log.append((contact_force_along(runner.world, down), runner.world.tcp_pose()[0][2]))

    event = runner.execute(motion, on_tick=sample)
    runner.hold(0.3)
    sample()
    forces, heights = np.array(log).T
    speeds = np.gradient(heights, runner.world.timestep_s)
    return config, event, np.column_stack([forces, heights, speeds])


@pytest.mark.parametrize("approach_m", [0.0, 0.05])
def test_contact_detection_onto_the_bench_stops_within_5_mm_of_the_threshold(approach_m):
    """At the contact speed all the way, or after a guarded approach that braked to it 2 cm above the
    bench: the same contact, at the contact speed, in less time."""
    config, event, log = _press_on_the_bench(approach_m)
    assert event.outcome is MotionOutcome.CONTACT and event.contact_axes == ("z",)
    forces, heights, speeds = log.T
    crossing = int(np.argmax(forces > 0.0))  # the fingertips touch
    assert -speeds[crossing] <= config.planning.contact_speed_m_per_s * 1.1
    crossing = int(np.argmax(forces >= config.planning.down_threshold_n))
    assert forces[crossing] >= config.planning.down_threshold_n
    travel_after = heights[crossing] - heights.min()
    assert travel_after < 0.005
    # It stopped where the fingertips meet the bench (1 cm below the TCP), pressing lightly.
    assert heights[-1] == pytest.approx(0.01, abs=0.003)
    assert 0.0 < forces[-1] < 15.0
    if approach_m:  # 5 cm at up to 0.25 m/s, 2 cm at 3 cm/s: under 1.3 s, against 2.5 s
        assert -speeds.min() > 0.15
        assert event.duration_s < 1.3
    else:
        assert -speeds.min() < 0.04
        assert event.duration_s > 2.3
    assert forces.max() < 30.0  # met at the contact speed: the stopping spring, no impact


def test_a_surface_met_during_the_guarded_approach_is_a_contact():
    """Perception put the bench 3 cm too low: the fingertips meet it at approach speed. The contact test is
    on all the way: the motion ends in contact, pressing lightly once at rest. The impact of fingertips
    on the rigid bench at 0.2 m/s peaks near 130 N for a tick or two: that is what the guard height is for."""
    config, event, log = _press_on_the_bench(approach_m=0.07 + 0.03 - 0.02)
    assert event.outcome is MotionOutcome.CONTACT
    forces, heights, speeds = log.T
    touch = int(np.argmax(forces > 0.0))
    assert -speeds[touch] > 0.1  # it was still fast when it touched
    assert heights[-1] == pytest.approx(0.01, abs=0.005)
    assert 60.0 < forces.max() < 200.0 and 0.0 < forces[-1] < 15.0


def test_contact_detection_with_nothing_to_hit_fails_at_its_bound():
    config = empty_cell()
    runner = new_runner(config)
    up = ContactDetectionMotion(np.array([0.0, 0.0, 1.0]), ContactSettings(threshold_n=3.0, speed_m_per_s=0.05,
                                                                          max_travel_m=0.08, max_duration_s=10.0))
    start_z = runner.world.tcp_pose()[0][2]
    event = runner.execute(up)
    assert event.outcome is MotionOutcome.FAILED
    assert "0.080 m" in event.reason
    assert event.travel_m == pytest.approx(0.08, abs=0.001)
    runner.hold(0.5)
    assert runner.world.tcp_pose()[0][2] - start_z < 0.082  # it stopped: no endless push
    slow = ContactDetectionMotion(np.array([0.0, 1.0, 0.0]), ContactSettings(threshold_n=3.0, speed_m_per_s=0.01,
                                                                            max_travel_m=1.0, max_duration_s=1.5))
    event = runner.execute(slow)
    assert event.outcome is MotionOutcome.FAILED and "1.5 s" in event.reason
    assert event.duration_s == pytest.approx(1.5, abs=0.05)
    with pytest.raises(ValueError, match="threshold_n"):
        ContactSettings(threshold_n=0.0, speed_m_per_s=0.1, max_travel_m=1, max_duration_s=1)


def test_contact_settings_are_checked_and_the_config_fills_them():
    """A field out of range is named when the settings are made; the guarded approach's speed and
    acceleration default to the contact ones; ``contact_motion_from_config`` hands the planning config and
    its keywords to the settings, the geometry to the motion."""
    base = dict(threshold_n=10.0, speed_m_per_s=0.03, max_travel_m=0.1, max_duration_s=5.0)
    for field, value in (("approach_m", -0.01), ("approach_speed_m_per_s", 0.01),
                         ("approach_acceleration_m_per_s2", 0.0), ("bound_overrun_m", np.inf),
                         ("stop_deceleration_m_per_s2", np.nan)):
        with pytest.raises(ValueError, match=field):
            ContactSettings(**base, **{field: value})
    settings = ContactSettings(**base)
    assert settings.approach_speed == 0.03 and settings.approach_acceleration == 0.5
    with pytest.raises(AttributeError):
        settings.threshold_n = 3.0  # frozen
    config = empty_cell(contact_speed_m_per_s=0.02, per_axis_stop=False).planning
    bound = np.array([0.1, 0.0, 0.0])
    motion = contact_motion_from_config(np.array([2.0, 0.0, 0.0]), config, threshold_n=4.0, name="seat",
                                        keep_height=True, approach_m=0.05, approach_speed_m_per_s=0.01,
                                        bound_point=bound, bound_overrun_m=0.002)
    assert motion.settings == ContactSettings(
        threshold_n=4.0, speed_m_per_s=0.02, max_travel_m=config.contact_max_travel_m,
        max_duration_s=config.contact_max_duration_s, acceleration_m_per_s2=config.contact_acceleration_m_per_s2,
        stop_deceleration_m_per_s2=config.contact_stop_deceleration_m_per_s2, per_axis=False,
        raise_threshold=config.raise_threshold_on_axis_stop, approach_m=0.05, approach_speed_m_per_s=0.02,
        approach_acceleration_m_per_s2=config.approach_acceleration_m_per_s2, bound_overrun_m=0.002, keep_height=True)
    assert motion.name == "seat" and motion.keep_height and not motion.keep_line and motion.threshold_n == 4.0
    np.testing.assert_array_equal(motion.direction, [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(motion.bound_point, bound)


def test_per_axis_stop_runs_in_the_given_frame():
    """In a box turned 30 deg about z, a diagonal slide of the box stops its x axis on a force along the
    box's x (not R's), goes on along the box's y, then stops there too — all without physics."""
    from cobot_fill.planning import MotionFeedback

    yaw = np.radians(30.0)
    box = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    u = box @ np.array([-1.0, -1.0, 0.0]) / np.sqrt(2)
    motion = ContactDetectionMotion(u, ContactSettings(threshold_n=10.0, speed_m_per_s=0.03, max_travel_m=1.0,
                                                       max_duration_s=10.0, adapt_stiffness=True), axes=box)
    position, rotation = np.zeros(3), np.eye(3)
    t, wrench = 0.0, np.zeros(6)
    motion.start(MotionFeedback(t, position, rotation, wrench))
    for _ in range(300):
        t += 0.001
        target = motion.update(MotionFeedback(t, position, rotation, wrench))
    np.testing.assert_allclose(box.T @ target.twist[:3], [-0.03 / np.sqrt(2)] * 2 + [0.0], atol=1e-9)
    # The box's -x wall pushes back: the robot's force on it is along the box's -x, 7.5 N > 10 N / sqrt 2.
    wrench = np.concatenate([box @ [-7.5, 0.0, 0.0], np.zeros(3)])
    for _ in range(100):
        t += 0.001
        target = motion.update(MotionFeedback(t, position, rotation, wrench))
    assert motion.contact_axes == ["x"] and motion.event is None
    velocity_in_box = box.T @ target.twist[:3]
    assert abs(velocity_in_box[0]) < 1e-12 and velocity_in_box[1] < 0.0
    np.testing.assert_allclose(motion.stiffness_direction, box @ [0.0, -1.0, 0.0], atol=1e-12)
    # Iteration 6: the y axis goes on alone, its threshold raised to the full 10 N.
    assert motion.axis_thresholds_n == {"y": pytest.approx(10.0)}
    wrench = np.concatenate([box @ [-7.5, -10.5, 0.0], np.zeros(3)])
    while motion.event is None and t < 1.0:
        t += 0.001
        target = motion.update(MotionFeedback(t, position, rotation, wrench))
    assert motion.event is not None and motion.event.outcome is MotionOutcome.CONTACT
    assert motion.event.contact_axes == ("x", "y")
    assert not target.twist.any()
    with pytest.raises(ValueError, match="rotation"):
        ContactDetectionMotion(u, ContactSettings(threshold_n=1.0, speed_m_per_s=0.1, max_travel_m=1, max_duration_s=1),
                               axes=2 * np.eye(3))


@pytest.mark.parametrize(("raise_threshold", "stops_at_7_5_n"), [(True, False), (False, True)])
def test_the_remaining_axis_of_a_diagonal_slide_goes_on_at_the_full_threshold(raise_threshold, stops_at_7_5_n):
    """The paper's iteration 6: once the contact along y is detected, the motion goes on along x only and
    F_ext,th(x) rises from 10 N / sqrt 2 to 10 N. With the rise switched off (the old behaviour), 7.5 N
    on x ends the slide; with it (the default), 7.5 N is not a contact and 10.5 N is."""
    from cobot_fill.planning import MotionFeedback

    u = np.array([-1.0, -1.0, 0.0]) / np.sqrt(2)
    motion = ContactDetectionMotion(u, ContactSettings(threshold_n=10.0, speed_m_per_s=0.03, max_travel_m=1.0,
                                                       max_duration_s=10.0, raise_threshold=raise_threshold))
    position, rotation, t = np.zeros(3), np.eye(3), 0.0

    def run(force_xy, ticks):
        nonlocal t
        wrench = np.array([*force_xy, 0.0, 0.0, 0.0, 0.0])
        for _ in range(ticks):
            t += 0.001
            motion.update(MotionFeedback(t, position, rotation, wrench))

    motion.start(MotionFeedback(t, position, rotation, np.zeros(6)))
    assert motion.axis_thresholds_n == {"x": pytest.approx(10 / np.sqrt(2)), "y": pytest.approx(10 / np.sqrt(2))}
    run((0.0, -7.5), 50)  # y meets its wall
    assert motion.contact_axes == ["y"]
    assert motion.axis_thresholds_n == {"x": pytest.approx(10.0 if raise_threshold else 10 / np.sqrt(2))}
    lines = motion.threshold_lines_in_robot()  # for the plots: where F_x meets the test, in R
    assert lines[0] == pytest.approx(-(10.0 if raise_threshold else 10 / np.sqrt(2))) and np.isnan(lines[1:]).all()
    run((-7.5, -7.5), 50)
    assert (motion.contact_axes == ["y", "x"]) is stops_at_7_5_n
    run((-10.5, -7.5), 50)
    assert motion.contact_axes == ["y", "x"]
    run((-10.5, -7.5), 200)
    assert motion.event is not None and motion.event.outcome is MotionOutcome.CONTACT
    # The config switch reaches the motion.
    config = parse_scenario({"planning": {"raise_threshold_on_axis_stop": raise_threshold}})
    assert contact_motion_from_config(u, config.planning, threshold_n=10.0).settings.raise_threshold is raise_threshold


@pytest.mark.parametrize("deceleration", [1.5, 3.0])
def test_an_axis_that_met_contact_comes_to_rest_at_the_configured_deceleration(deceleration):
    """The target's speed on the stopped axis falls by ``contact_stop_deceleration_m_per_s2`` x dt a tick
    (the damping's feed-forward ramps, it does not jump), to rest in 0.03 / deceleration seconds."""
    from cobot_fill.planning import MotionFeedback

    config = empty_cell(contact_stop_deceleration_m_per_s2=deceleration).planning
    motion = contact_motion_from_config(np.array([0.0, -1.0, 0.0]), config, threshold_n=10.0)
    position, rotation, t = np.zeros(3), np.eye(3), 0.0
    motion.start(MotionFeedback(t, position, rotation, np.zeros(6)))
    for _ in range(200):  # up to the contact speed (0.5 m/s^2: 60 ms)
        t += 0.001
        target = motion.update(MotionFeedback(t, position, rotation, np.zeros(6)))
    assert target.twist[1] == pytest.approx(-0.03)
    pushing = np.array([0.0, -10.5, 0.0, 0.0, 0.0, 0.0])
    speeds = []
    while motion.event is None and t < 1.0:
        t += 0.001
        speeds.append(motion.update(MotionFeedback(t, position, rotation, pushing)).twist[1])
    steps = np.diff([-0.03, *speeds])
    assert steps.max() == pytest.approx(deceleration * 0.001)
    assert len(speeds) == pytest.approx(0.03 / deceleration / 0.001, abs=1)


@pytest.mark.parametrize("per_axis", [True, False])
def test_a_slide_stops_at_its_travel_bound_and_an_axis_in_contact_keeps_its_contact(per_axis):
    """``bound_point``: with nothing met (a light neighbour pushed along reads no force), an axis stops once
    the TCP is the overrun past the bound along it; the other axis goes on to its contact. Without the
    bound, the same slide runs on to its travel limit."""
    from cobot_fill.planning import MotionFeedback

    u = np.array([-1.0, -1.0, 0.0]) / np.sqrt(2)
    bound = np.array([-0.010, -0.050, 0.0])

    def slide(bound_point, wall_y=-0.040):
        settings = ContactSettings(threshold_n=10.0, speed_m_per_s=0.03, max_travel_m=0.1, max_duration_s=10.0,
                                   per_axis=per_axis, bound_overrun_m=0.002)
        motion = ContactDetectionMotion(u, settings, bound_point=bound_point)
        position, rotation, t = np.zeros(3), np.eye(3), 0.0
        motion.start(MotionFeedback(t, position, rotation, np.zeros(6)))
        while motion.event is None and t < 10.0:
            t += 0.001
            force = np.zeros(6)
            if position[1] <= wall_y:  # a wall across -y, 1000 N/m: the robot pushes it along -y
                force[1] = 1000.0 * (position[1] - wall_y)
            target = motion.update(MotionFeedback(t, position, rotation, force))
            position = target.position.copy()  # the TCP follows its target (stiff, nothing in the way)
        return motion, position

    motion, position = slide(bound)
    assert motion.event is not None
    if per_axis:
        # x passes the bound's -10 mm by the 2 mm overrun and stops; y goes on to the wall at -40 mm.
        assert motion.event.outcome is MotionOutcome.CONTACT
        assert motion.event.bounded_axes == ("x",) and motion.event.contact_axes == ("y",)
        assert position[0] == pytest.approx(-0.012, abs=0.0005)
        assert position[1] < -0.040
    else:
        # One test along u: the TCP is 2 mm past the bound along u, short of the wall.
        assert motion.event.outcome is MotionOutcome.BOUNDED
        assert motion.event.bounded_axes == ("x", "y") and motion.event.contact_axes == ()
        assert float((position - bound) @ u) == pytest.approx(0.002, abs=0.0005)
    unbounded, position = slide(None, wall_y=-1.0)
    assert unbounded.event.outcome is MotionOutcome.FAILED and not unbounded.event.bounded_axes
    assert float(position @ u) == pytest.approx(0.1, abs=0.001)
    with pytest.raises(ValueError, match="bound_point"):
        ContactDetectionMotion(u, ContactSettings(threshold_n=1.0, speed_m_per_s=0.1, max_travel_m=1, max_duration_s=1),
                               bound_point=np.array([np.nan, 0.0, 0.0]))
