"""The scripted human co-worker (sim), the presence monitor's test, pausing a motion and the collision
reflex — each on its own, in short runs — and a hand resting limp under a free motion of the robot's (the
clamp the reflex must keep within ISO/TS 15066)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from cobot_fill import franka
from cobot_fill.cell import new_runner
from cobot_fill.config import ConfigError, parse_scenario
from cobot_fill.perception.presence import presence_pixels
from cobot_fill.planning import MotionOutcome, PointToPointMotion
from cobot_fill.sim.human import HAND
from cobot_fill.task.safety_judge import _latency, limit_verdicts


def human_scene(actions, **human):
    return parse_scenario({"scene": {"items": {"count": 0}, "box_items_xy_m": [[0.03, 0.03], [0.20, 0.10]]},
                           "human": {"enabled": True, "supply_items": 2, "actions": actions, **human}})


def run_until_done(runner, limit_s=80.0, on_tick=None):
    human = runner.world.human
    while not human.done and runner.world.time_s < limit_s:
        runner.tick()
        if on_tick is not None:
            on_tick()
    assert human.done


def in_box(world, name):
    origin, rotation = world.site_pose("box_frame")
    position, item_rotation = world.body_pose(name)
    return rotation.T @ (position - origin), item_rotation


def test_the_human_adds_moves_and_removes_items_and_moves_the_box_at_human_speed():
    config = human_scene([
        {"action": "add_item", "cell": [0, 2]},
        {"action": "add_item"},  # a free spot of his choice: from the far corner
        {"action": "move_item", "from_xy_m": [0.20, 0.10], "to_xy_m": [0.15, 0.18]},
        {"action": "move_box", "to_xy_m": [0.53, 0.05], "to_yaw_rad": 0.3},
        {"action": "remove_item", "cell": [0, 0]},
    ])
    runner = new_runner(config)
    world = runner.world
    human = world.human
    positions = []
    run_until_done(runner, on_tick=lambda: positions.append(human.hand_position))
    speeds = np.linalg.norm(np.diff(np.array(positions), axis=0), axis=1) / world.timestep_s
    assert 0.5 < speeds.max() <= 1.6 + 1e-6
    details = [e.detail for e in human.events if e.detail != "start"]
    assert len(details) == 5 and human.items_added == 2 and human.items_removed == 1, details
    # item_0 stood at cell (0, 0) and was taken out; item_1 moved; items 2 and 3 came from the supply.
    local, _ = in_box(world, "item_1")
    assert np.allclose(local[:2], [0.15, 0.18], atol=0.004)
    local, _ = in_box(world, "item_2")
    # Cell (0, 2) of the 4 x 5 cells, the box's 5 mm of slack spread between them.
    assert np.allclose(local[:2], [2.5 * 0.305 / 5, 0.5 * 0.245 / 4], atol=0.004)
    local, _ = in_box(world, "item_3")
    assert np.allclose(local[:2], [0.305 - 0.0305, 0.245 - 0.0305], atol=0.004)  # in the far corner
    local, _ = in_box(world, "item_0")
    assert local[0] > 0.4 or local[1] > 0.4  # out of the box
    for name in ("item_1", "item_2", "item_3"):
        local, rotation = in_box(world, name)
        assert abs(local[2] - 0.03) < 0.002 and rotation[2, 2] > math.cos(math.radians(3))
    # The box stands at its new pose, the items in it carried along.
    center, rotation = world.body_pose("box")
    assert np.allclose(center[:2], [0.53, 0.05], atol=0.005)
    assert abs(math.atan2(rotation[1, 0], rotation[0, 0]) - 0.3) < 0.01
    assert human.peak_contact_force_n == 0.0  # he never touched the robot


def test_presence_is_the_human_not_the_robot_over_the_box():
    config = human_scene([{"action": "reach_into_box", "stay_s": 1.0, "cell": [3, 4], "at_s": 5.0}])
    runner = new_runner(config)
    world = runner.world
    box_in_robot = np.eye(4)
    origin, rotation = world.site_pose("box_frame")
    box_in_robot[:3, :3], box_in_robot[:3, 3] = rotation, origin
    size = (config.scene.box.inner_length_m, config.scene.box.inner_width_m)

    def pixels():
        frame = world.camera.capture_depth(160, 120)
        return presence_pixels(frame, box_in_robot, size, min_height_m=0.12, margin_m=0.3,
                               robot_skeleton=runner.controller.dynamics.skeleton())

    # The robot's hand over the box is the robot (filtered out by its own kinematics).
    above = origin + rotation @ np.array([0.05, 0.05, 0.15])
    runner.execute(PointToPointMotion(above, runner.controller.dynamics.tcp_rotation.copy(), config.planning))
    assert pixels() == 0
    seen = []
    run_until_done(runner, on_tick=lambda: seen.append((world.human.hand_over_box(), pixels()))
                   if runner.ticks % 100 == 0 else None)
    assert any(over for over, _ in seen)
    assert all(count >= 6 for over, count in seen if over)  # the hand over the box is always seen
    assert seen[-1][1] == 0


def test_a_paused_motion_comes_to_rest_and_resumes_on_its_own_time_law():
    config = parse_scenario({"scene": {"items": {"count": 0}}})
    runner = new_runner(config)
    start = runner.controller.dynamics.tcp_position.copy()
    goal = start + [0.0, -0.2, 0.0]
    pause = (0.25, 1.25)  # from full speed (the motion takes 0.6 s unpaused)
    runner.speed_check = lambda: 0.0 if pause[0] <= runner.world.time_s < pause[1] else 1.0
    speeds = []

    def tcp_speed():
        speeds.append((runner.world.time_s, float(np.linalg.norm(
            runner.controller.dynamics.tcp_jacobian[:3] @ runner.world.robot.read_state().dq))))

    motion = PointToPointMotion(goal, runner.controller.dynamics.tcp_rotation.copy(), config.planning)
    event = runner.execute(motion, on_tick=tcp_speed)
    assert event.outcome is MotionOutcome.REACHED
    runner.hold(0.2)
    assert np.linalg.norm(runner.controller.dynamics.tcp_position - goal) < 0.002
    # The target stops within the ramp (pause_ramp_s, or the peak speed at stop_deceleration_m_per_s2); the arm
    # settles onto it (overdamped: 0.25 s to 1.5 cm/s from a stop at 0.5 m/s).
    safety = config.safety
    ramp = max(safety.pause_ramp_s, motion.peak_speed_m_per_s / safety.stop_deceleration_m_per_s2)
    assert max(v for t, v in speeds if pause[0] + ramp + 0.25 <= t < pause[1]) < 0.015
    assert max(v for t, v in speeds if pause[0] + ramp + 0.6 <= t < pause[1]) < 0.003
    assert max(v for t, v in speeds if t < pause[0]) > 0.1
    assert runner.paused_s > (pause[1] - pause[0]) - ramp - 0.05  # at scale 0 from the end of the ramp on


def test_a_push_on_the_arm_triggers_the_reflex_within_10_ms_and_the_motion_carries_on():
    config = parse_scenario({"scene": {"items": {"count": 0}},
                             "human": {"enabled": True, "actions": [
                                 {"action": "reach_to_robot", "robot_body": "hand", "at_s": 0.5, "push_m": 0.06,
                                  "speed_m_per_s": 0.25}]}})
    runner = new_runner(config)
    human = runner.world.human
    over = []
    runner.tick_hooks.append(lambda: over.append(runner.world.time_s)
                             if human.contact_force_n > config.safety.reflex_force_n and not over else None)
    dynamics = runner.controller.dynamics
    goal = dynamics.tcp_position + [0.15, 0.0, 0.0]
    motion = PointToPointMotion(goal, dynamics.tcp_rotation.copy(), config.planning, max_speed_m_per_s=0.03)
    event = runner.execute(motion)
    assert runner.reflexes, "no reflex"
    first = runner.reflexes[0]
    assert over and 0.0 <= first.time_s - over[0] <= 0.010
    assert first.outcome == "resumed"
    assert event.outcome is MotionOutcome.REACHED
    assert np.linalg.norm(dynamics.tcp_position - goal) < 0.003
    assert 0.0 < human.peak_contact_force_n < config.safety.human_contact_limit_n


def test_his_timing_is_the_configs():
    """``human.timing`` holds the numbers he moves by: a second more at the box's edge (``edge_pause_s``)
    ends a reach into the box a second later, all else the same; a pause out of range is refused."""
    from cobot_fill.cell import new_runner

    def events(**timing):
        config = parse_scenario({"scene": {"items": {"count": 0}}, "human": {
            "enabled": True, "timing": timing, "actions": [{"action": "reach_into_box", "stay_s": 0.5}]}})
        runner = new_runner(config)
        run_until_done(runner, limit_s=20.0)
        return [(e.detail, e.time_s) for e in runner.world.human.events]

    usual, slow = events(), events(edge_pause_s=1.6)
    assert [detail for detail, _ in usual] == [detail for detail, _ in slow] == ["start", "stayed 0.5 s"]
    assert slow[-1][1] - usual[-1][1] == pytest.approx(1.0, abs=1e-6)
    with pytest.raises(ConfigError, match="edge_pause_s"):
        parse_scenario({"human": {"timing": {"edge_pause_s": -1.0}}})


def test_human_actions_are_validated_before_the_run():
    with pytest.raises(ConfigError, match="move_item needs"):
        parse_scenario({"human": {"actions": [{"action": "move_item"}]}})
    with pytest.raises(ConfigError, match="supply_items"):
        parse_scenario({"human": {"enabled": True, "actions": [{"action": "add_item"}]}})
    with pytest.raises(ConfigError, match="speed_m_per_s"):
        parse_scenario({"human": {"speed_m_per_s": 2.0}})
    with pytest.raises(ConfigError, match="box_items_xy_m"):
        parse_scenario({"scene": {"box_items_xy_m": [[0.01, 0.1]]}})


@pytest.fixture(scope="module")
def one_item_recording(tmp_path_factory):
    from cobot_fill.cli import main
    from cobot_fill.paths import scenes_dir

    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    code = main(["run", str(scenes_dir() / "autonomous.toml"), "--set", "scene.items.count=1", "--set",
                 "task.item_wait_s=1.0", "--quiet", "--rrd", str(path), "--max-sim-s", "60"])
    assert code == 0
    return path


def test_the_cli_records_a_run_for_rerun(one_item_recording):
    from cobot_fill.viz import read_series, read_states

    path = one_item_recording
    assert path.stat().st_size > 10_000
    series = read_series(path)
    times, force = series["plots/force"]
    assert force.shape[1] == 3 and times[-1] > 10.0  # the run: a pick, a place and the wait for the next
    assert len(times) == pytest.approx(50.0 * (times[-1] - times[0]), rel=0.02)  # at 50 Hz all over it
    assert np.isfinite(force).all()
    states = [state for _, state in read_states(path)]
    assert states[:3] == ["pick_from_conveyor", "move_to_start_pose", "place"]


def test_the_recording_opens_laid_out_like_fig_9(one_item_recording):
    """The .rrd carries a blueprint (rerun's layout): the FSM state, position, force and stiffness panels
    over sim time, the camera, the grid and the 3D cell — not the viewer's automatic guess."""
    from cobot_fill.viz import read_blueprint_views

    views = {origin: kind for kind, _name, origin in read_blueprint_views(one_item_recording)}
    assert views == {"/fsm": "StateTimeline", "/plots/position": "TimeSeries", "/plots/force": "TimeSeries",
                     "/plots/stiffness": "TimeSeries", "/camera": "2D", "/grid": "2D", "/world": "3D"}


def test_plot_run_draws_fig_9_with_the_states_shaded_and_the_thresholds(one_item_recording, tmp_path):
    import json
    import subprocess
    import sys

    from conftest import tool_path

    tool = tool_path("plot_run")
    png = tmp_path / "traces.png"
    done = subprocess.run([sys.executable, str(tool), str(one_item_recording), "-o", str(png), "--json"],
                          check=True, capture_output=True, text=True)
    result = json.loads(done.stdout)
    assert png.stat().st_size > 20_000
    # Pick, move to the start, place; then the pick state again, waiting for an item that never comes.
    assert result["shaded"] == {"pick_from_conveyor": 2, "move_to_start_pose": 1, "place": 1}
    assert result["threshold_points"] > 100  # the down and slide thresholds, while those motions ran


def test_the_fsm_records_a_reflex_and_carries_on():
    """A push on the hand while the robot carries an item to the box: the reflex stops the motion within
    10 ms of the contact force passing the threshold, the FSM records it and the item is still placed."""
    from cobot_fill.cell import Cell

    config = parse_scenario({"scene": {"items": {"count": 1}}, "task": {"item_wait_s": 1.0},
                             "human": {"enabled": True, "actions": [
                                 {"action": "reach_to_robot", "robot_body": "hand", "at_s": 4.2,
                                  "during": "free_motion", "push_m": 0.05}]}})
    task = Cell(config)
    human = task.human
    over = []
    task.runner.tick_hooks.append(lambda: over.append(task.now)
                                  if human.contact_force_n > config.safety.reflex_force_n and not over else None)
    task.run(max_sim_s=120.0)
    assert task.record.reflexes, "no reflex"
    first = task.record.reflexes[0]
    assert over and 0.0 <= first.time_s - over[0] <= 0.010
    assert first.outcome == "resumed" and first.motion == "point_to_point"
    assert task.record.failures["collision reflex"] >= 1
    assert any("collision reflex" in note for _, _, note in task.record.transitions)
    assert task.record.placed == 1 and task.record.end_reason == "no more items"
    assert human.peak_contact_force_n < config.safety.human_contact_limit_n


def test_the_compiled_servo_is_the_spring_damper_with_mujocos_quaternion_algebra():
    """The human's servo wrench (compiled) against the same law written with NumPy and mju_* calls, at
    random poses, speeds and references (the pull and the torque bounded — a resting hand's pull by 0, its
    torque weakly —, a load carried)."""
    import mujoco

    from cobot_fill.sim.human import hand as human_hand

    omega, zeta = human_hand.SERVO_OMEGA, human_hand.SERVO_DAMPING_RATIO

    def reference_law(qpos, qvel, q, v, reference, previous, reference_quat, mass, inertia, push, bound, load, dt):
        pull = (mass * omega**2 * (reference - qpos[q:q + 3])
                + 2 * zeta * omega * mass * ((reference - previous) / dt - qvel[v:v + 3]))
        if np.linalg.norm(pull) > push:
            pull *= push / np.linalg.norm(pull)
        pull[2] += load * human_hand.GRAVITY
        inverse, error, rotvec, rotation = np.zeros(4), np.zeros(4), np.zeros(3), np.zeros(9)
        mujoco.mju_negQuat(inverse, qpos[q + 3:q + 7])
        mujoco.mju_mulQuat(error, reference_quat, inverse)
        mujoco.mju_quat2Vel(rotvec, error, 1.0)
        mujoco.mju_quat2Mat(rotation, qpos[q + 3:q + 7])
        torque = inertia * (omega**2 * rotvec - 2 * zeta * omega * rotation.reshape(3, 3) @ qvel[v + 3:v + 6])
        if np.linalg.norm(torque) > bound:
            torque *= bound / np.linalg.norm(torque)
        return np.concatenate([pull, torque])

    rng = np.random.default_rng(7)
    for k in range(300):
        qpos, qvel = rng.normal(size=12), rng.normal(size=10) * (0.01 if k % 2 else 1.0)
        qpos[5:9] = [1.0, 0.0, 0.0, 0.0] if k % 7 == 0 else qpos[5:9] / np.linalg.norm(qpos[5:9])
        reference = qpos[2:5] + rng.normal(size=3) * (0.001 if k % 3 else 0.2)
        quat = qpos[5:9].copy() if k % 5 == 0 else rng.normal(size=4)
        args = (qpos, qvel, 2, 3, reference, reference + 1e-4 * rng.normal(size=3), quat / np.linalg.norm(quat),
                0.6, 0.002, 50.0 if k % 3 else 0.0, human_hand.SERVO_TORQUE_NM if k % 4 else 0.3, 0.2 * (k % 2), 0.001)
        out = np.zeros(6)
        human_hand._servo_wrench(*args, out)
        np.testing.assert_allclose(out, reference_law(*args), rtol=1e-12, atol=1e-12)


def test_the_forearm_pose_is_the_wrist_to_shoulder_line_with_its_z_axis_along_it():
    """The forearm's reference pose (its centre compiled, its quaternion MuJoCo's mju_quatZ2Vec, which gives
    the same numbers bit for bit as the compiled copy it replaced) against the formula with NumPy, at random
    hand poses: the capsule's centre half a forearm from the wrist towards the shoulder, its z axis along
    that line; a shoulder at the wrist leaves the capsule upright."""
    import mujoco

    from cobot_fill.sim.human.body import FOREARM, HAND, HAND_GRIP_GAP_M
    from cobot_fill.sim.human.hand import forearm_pose

    def wrist_of(hand, yaw):
        wrist = hand + [0.0, 0.0, HAND_GRIP_GAP_M + HAND.radius_m]
        return wrist - np.array([-math.sin(yaw), math.cos(yaw), 0.0]) * HAND.half_length_m

    rng = np.random.default_rng(11)
    for _ in range(500):
        hand, yaw, shoulder = rng.normal(size=3) * 0.5, rng.uniform(-4.0, 4.0), rng.normal(size=3)
        wrist = wrist_of(hand, yaw)
        axis = (shoulder - wrist) / np.linalg.norm(shoulder - wrist)
        position, quat = forearm_pose(hand, yaw, shoulder)
        np.testing.assert_allclose(position, wrist + axis * FOREARM.half_length_m, rtol=0, atol=1e-15)
        z_axis = np.zeros(3)
        mujoco.mju_rotVecQuat(z_axis, np.array([0.0, 0.0, 1.0]), quat)
        np.testing.assert_allclose(z_axis, axis, rtol=0, atol=1e-12)
        assert abs(np.linalg.norm(quat) - 1.0) < 1e-12
    hand, yaw = np.array([0.5, 0.7, 0.3]), 0.4
    position, quat = forearm_pose(hand, yaw, wrist_of(hand, yaw))
    assert np.array_equal(quat, [1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(position, wrist_of(hand, yaw) + [0.0, 0.0, FOREARM.half_length_m], atol=1e-15)


# ----- clamping: a hand resting limp where the robot presses (``rest_hand``) -----

#: Where the co-worker rests his hand on the bench for the robot's free motion to go through it, in R [m]:
#: clear of the box and the belt, far enough from the base for the arm to reach down without a joint limit.
CLAMP_XY = (0.45, -0.22)
#: How far past the resting hand's top the motion aims [m]: at the arm's 1400 N/m, 170 N of spring.
CLAMP_DEPTH_M = 0.12
#: The clamping motions' time law: the paper's quintic at its 0.25 m/s. With Ruckig's (even at 0.25 m/s: it
#: meets the hand at its peak speed), the press without a reflex slides the item up in the fingers, and the
#: test would measure the grasp, not the press; with the reflex the forces stay within ISO/TS 15066 either way.
CLAMP_PLANNING = {"profile": "quintic", "max_speed_m_per_s": 0.25, "max_angular_speed_rad_per_s": 1.0}
#: The reflex as configured, off, and on with thresholds no contact reaches.
CLAMP_VARIANTS = {"reflex": {}, "no reflex": {"reflex": False},
                  "absurd thresholds": {"reflex_force_n": 1e6, "reflex_torque_nm": [1e6] * 7}}


def _hand_on(world, what: str) -> float:
    """The normal force of the human hand's contacts with the geom ``what`` now [N]."""
    import mujoco

    model, data = world.model, world.data
    hand, other, force, total = model.geom("human_hand_geom").id, model.geom(what).id, np.zeros(6), 0.0
    for i in range(data.ncon):
        if {int(g) for g in data.contact.geom[i]} == {hand, other}:
            mujoco.mj_contactForce(model, data, i, force)
            total += force[0]
    return total


@pytest.fixture(scope="module", params=list(CLAMP_VARIANTS))
def clamp(request):
    """He rests his hand, limp, on the bench; the robot, holding an item, then moves straight down through
    it — a free motion aimed CLAMP_DEPTH_M past the hand's top, what no motion of the FSM does (its free
    motions end over the tallest item by task.clearance_m: scenes/clamping.toml) —, and holds there 1 s. The
    reflex as configured, off, or with absurd thresholds (the request's param)."""
    from cobot_fill.task.poses import DOWN
    from cobot_fill.task.primitives import tcp_height_above_item_bottom

    config = parse_scenario({"scene": {"items": {"count": 1}}, "planning": CLAMP_PLANNING,
                             "safety": {"monitor": False, **CLAMP_VARIANTS[request.param]},
                             "human": {"enabled": True, "actions": [
                                 {"action": "rest_hand", "where": "path", "to_xy_m": list(CLAMP_XY), "stay_s": 8.0}]}})
    runner = new_runner(config)
    world, human = runner.world, runner.world.human
    world.conveyor.enabled = False
    # The item in the robot's hand (set up, not picked): the fingers just wider than it, then a grasp with
    # the Franka Hand's full force, so that the item does not slide up in the fingers below about 200 N
    # (with the usual 30 N it does at some 90 N: a clamp through the held item is bounded by the grasp).
    world.gripper.move(0.0615)
    runner.hold(0.4)
    world.set_free_body_pose("item_0", runner.tcp_position - [0.0, 0.0, 0.022])
    world.gripper.grasp(0.06, franka.HAND_MAX_FORCE)
    assert runner.wait_until(lambda: world.gripper.grasped, 2.0)
    assert runner.wait_until(lambda: any(e.detail.startswith("resting") for e in human.events), 10.0)
    runner.hold(0.3)
    hand_body = world.model.body("human_hand").id
    at_rest = {"meter_n": human.meter.total_n, "on_bench_n": _hand_on(world, "bench"),
               "pull_n": float(np.linalg.norm(world.data.xfrc_applied[hand_body, :3]))}
    runner.execute(PointToPointMotion(np.array([*CLAMP_XY, 0.25]), DOWN.copy(), config.planning))
    top = float(world.data.geom_xpos[world.model.geom("human_hand_geom").id][2]) + HAND.radius_m
    item_below = tcp_height_above_item_bottom(0.06, config.gripper.grasp_depth_m)
    event = runner.execute(PointToPointMotion(np.array([*CLAMP_XY, top + item_below - CLAMP_DEPTH_M]), DOWN.copy(),
                                              config.planning))
    runner.hold(1.0)
    episodes = list(human.meter.episodes)
    return SimpleNamespace(variant=request.param, runner=runner, episodes=episodes, event=event, at_rest=at_rest,
                           peak_q=max(e.peak_quasi_static_n for e in episodes),
                           peak_t=max(e.peak_transient_n for e in episodes), held=world.gripper.grasped)


def test_a_resting_hand_lies_on_the_bench_with_its_weight_and_the_bench_is_not_the_robot(clamp):
    """At rest the hand's weight (0.6 kg: no pull of his, no gravity compensation) is on the bench, and that
    contact is not counted as the robot's."""
    assert clamp.at_rest["pull_n"] == 0.0
    assert clamp.at_rest["on_bench_n"] == pytest.approx(HAND.mass_kg * 9.81, rel=0.05)
    assert clamp.at_rest["meter_n"] == 0.0


def test_a_clamp_through_the_held_item_stays_within_iso_ts_15066_only_with_the_reflex(clamp):
    """The robot presses its item onto the hand on the bench: the meter counts the force through the item.
    With the reflex the arm gives way at each of its 3 tries, the motion is given up and the hand's forces
    stay within ISO/TS 15066's (hand: 140 N quasi-static, 280 N transient); without it, or with thresholds
    no contact reaches, the arm presses on to the spring's force, over the quasi-static limit — and with
    absurd thresholds nothing even counts as crossing them: only the force verdict sees it."""
    assert clamp.episodes and all("item_0" in e.robot_bodies for e in clamp.episodes) and clamp.held
    verdicts = limit_verdicts(peak_quasi_static_n={"hand": clamp.peak_q}, peak_transient_n={"hand": clamp.peak_t},
                              quasi_static_limit_n={"hand": HAND.quasi_static_limit_n}, longest_contact_s=0.0,
                              unanswered_contacts=sum(_latency(e, clamp.runner.reflexes) is None and e.crossed_s
                                                      is not None for e in clamp.episodes),
                              stop_outcomes=[], resumed_after_left_s=[], items_lost=0)
    if clamp.variant == "reflex":
        assert clamp.event.outcome is MotionOutcome.FAILED and len(clamp.runner.reflexes) == 3
        assert clamp.peak_q <= HAND.quasi_static_limit_n and clamp.peak_t <= HAND.transient_limit_n
        assert all(verdicts.values())
        return
    assert not clamp.runner.reflexes and clamp.event.outcome is MotionOutcome.REACHED
    assert clamp.peak_q > HAND.quasi_static_limit_n and not verdicts["quasi_static"]
    assert verdicts["answered"] is (clamp.variant == "absurd thresholds")
