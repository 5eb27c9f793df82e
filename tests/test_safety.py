"""Safety with a human who is not polite (``docs/human.md``): his hand and forearm have mass and give way
(ISO/TS 15066's body model), the reflex watches every state of the arm, nothing deadlocks, and speed and
separation monitoring slows and stops the arm. Short runs in sim time."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import load_tool

from cobot_fill.cell import new_runner
from cobot_fill.config import parse_scenario
from cobot_fill.planning import MotionOutcome, PointToPointMotion, contact_motion_from_config
from cobot_fill.sim.human import FOREARM, HAND
from cobot_fill.sim.human.body import ContactEpisode
from cobot_fill.task.safety import PresenceMonitor, separation_model, ssm_scale
from cobot_fill.task.safety_judge import REFLEX_LATENCY_S, SafetyJudge, _latency, limit_verdicts


def push_scene(body="hand", speed=0.5, at_s=0.5, **safety):
    return parse_scenario({"scene": {"items": {"count": 0}}, "safety": safety,
                           "human": {"enabled": True, "actions": [
                               {"action": "reach_to_robot", "robot_body": body, "at_s": at_s, "push_m": 0.05,
                                "speed_m_per_s": speed}]}})


def test_the_body_regions_are_iso_ts_15066s():
    assert (HAND.mass_kg, HAND.spring_n_per_m, HAND.quasi_static_limit_n) == (0.6, 75_000.0, 140.0)
    assert (FOREARM.mass_kg, FOREARM.spring_n_per_m, FOREARM.quasi_static_limit_n) == (2.0, 40_000.0, 160.0)
    runner = new_runner(push_scene())
    model = runner.world.model
    for region in (HAND, FOREARM):
        body = model.body(f"human_{region.name}")
        assert model.body_subtreemass[body.id] == pytest.approx(region.mass_kg)
        skin = [model.joint(f"human_{region.name}_skin_{axis}") for axis in "xyz"]
        assert all(model.jnt_stiffness[j.id] == region.spring_n_per_m for j in skin)


@pytest.mark.parametrize("reflex", [True, False])
def test_a_fast_push_is_answered_by_the_reflex_and_the_judge_sees_when_it_is_not(reflex):
    """A push on the hand at 1 m/s crosses the reflex's thresholds. With the reflex on, every crossing is
    answered within 10 ms (the judge's latency) and the arm gives way; with it off no reflex answers, the
    judge counts every crossing unanswered and the arm stands stiff — the verdict is the robot's, not the
    human's own bound on how hard he pushes."""
    runner = new_runner(push_scene(speed=1.0, reflex=reflex))
    start = runner.controller.dynamics.tcp_position.copy()
    moved = [0.0]
    runner.tick_hooks.append(lambda: moved.__setitem__(0, max(moved[0], float(np.linalg.norm(
        runner.controller.dynamics.tcp_position - start)))))
    runner.hold(4.0)
    crossed = [e for e in runner.world.human.meter.episodes if e.crossed_s is not None]
    assert crossed, "the push never crossed the thresholds"
    latencies = [_latency(e, runner.reflexes) for e in crossed]
    if reflex:
        assert all(latency is not None and latency <= REFLEX_LATENCY_S for latency in latencies), latencies
        assert moved[0] > 0.01  # it gave way
    else:
        assert not runner.reflexes and all(latency is None for latency in latencies)  # unanswered
        assert moved[0] < 50.0 / runner.config.controller.k_high_n_per_m + 0.01  # stiff: F / K and no more


@pytest.mark.parametrize("body", ["hand", "link4"])
def test_the_contact_meter_feels_what_the_robots_observer_feels(body):
    """The meter's J^T f (the ground truth the reflex's latency is judged against) agrees with the robot's
    own momentum observer during a steady push, signs included, whichever geom MuJoCo puts first (the
    hand's box comes after the human's capsule, link 4's capsule before it)."""
    runner = new_runner(push_scene(body=body, speed=0.25, reflex=False))
    meter = runner.world.human.meter
    pairs = []
    runner.tick_hooks.append(lambda: pairs.append((meter.total_n, meter.joint_torque_nm.copy(),
                                                   runner.controller.observer.residual.copy())))
    runner.hold(10.0)
    steady = [(truth, seen) for force, truth, seen in pairs[-3000:] if force > 3.0]
    assert len(steady) > 1000, "no steady push"
    errors = [np.linalg.norm(truth - seen) / np.linalg.norm(seen) for truth, seen in steady]
    assert float(np.median(errors)) < 0.2


@pytest.mark.parametrize("carried", [False, True])
def test_a_crossing_is_a_push_the_joints_feel(carried, monkeypatch):
    """A fast push on the hand crosses the reflex thresholds; the same push with the joints feeling
    nothing of it (as when the environment carries it: every arm contact's torque taken as zero) does not,
    though its force and its own J^T f are the same."""
    runner = new_runner(push_scene(speed=1.0, reflex=False))
    if carried:  # no contact counts as the arm's for what the joints feel
        monkeypatch.setattr(runner.world.human.meter, "_arm_geom", np.zeros_like(runner.world.human.meter._arm_geom))
    runner.hold(6.0)
    episodes = runner.world.human.meter.episodes
    assert episodes and max(e.peak_transient_n for e in episodes) > 40.0
    crossed = [e for e in episodes if e.crossed_s is not None]
    assert (not crossed) if carried else crossed


def _push_and_watch(runner, run):
    """Run ``run()`` while the human pushes; return the reflexes and the TCP's travel during the first."""
    tcp = []
    runner.tick_hooks.append(lambda: tcp.append((runner.world.time_s, runner.controller.dynamics.tcp_position.copy())))
    result = run()
    human = runner.world.human
    crossed = [e for e in human.meter.episodes if e.crossed_s is not None]
    assert runner.reflexes and crossed, "no reflex, or no push crossed the threshold"
    reflex = runner.reflexes[0]
    latency = _latency(crossed[0], runner.reflexes)
    assert latency is not None and latency <= REFLEX_LATENCY_S
    during = [p for t, p in tcp if reflex.time_s <= t <= reflex.time_s + reflex.cleared_after_s]
    yielded = float(np.linalg.norm(during[-1] - during[0]))
    assert yielded > 0.005, f"the arm did not give way ({yielded * 1000:.1f} mm)"
    assert reflex.outcome == "resumed"
    return result


@pytest.mark.parametrize("state", ["free_motion", "contact", "paused", "hold"])
def test_a_push_in_each_state_of_the_arm_trips_the_reflex_and_the_arm_gives_way(state):
    config = push_scene(speed=0.5)
    runner = new_runner(config)
    dynamics = runner.controller.dynamics
    start = dynamics.tcp_position.copy()
    goal = start + [0.15, 0.0, 0.0]

    def run():
        if state == "free_motion":
            return runner.execute(PointToPointMotion(goal, dynamics.tcp_rotation.copy(), config.planning,
                                                     max_speed_m_per_s=0.03))
        if state == "contact":  # a contact-detection motion down, into free air: the push is across u
            # (0.25 m: 0.3 m stretches joint 4 to 0.06 rad of its limit, where the joint-limit spring, not
            # the descent's line, has the last word)
            return runner.execute(contact_motion_from_config(np.array([0.0, 0.0, -1.0]), config.planning,
                                                             threshold_n=3.0, max_travel_m=0.25, name="lower",
                                                             keep_line=True))
        if state == "paused":
            runner.speed_check = lambda: 0.0 if runner.world.time_s < 6.0 else 1.0
            return runner.execute(PointToPointMotion(goal, dynamics.tcp_rotation.copy(), config.planning))
        runner.hold(6.0)
        return None

    event = _push_and_watch(runner, run)
    if state in ("free_motion", "paused"):
        assert event.outcome is MotionOutcome.REACHED
        runner.hold(0.5)
        assert np.linalg.norm(dynamics.tcp_position - goal) < 0.002
    if state == "contact":  # pushed aside, the descent went back onto its line
        assert np.linalg.norm(dynamics.tcp_position[:2] - start[:2]) < 0.003
    if state == "paused":
        assert [outcome for _, _, outcome in runner.stops] == ["reflex", "resumed"]  # pushed, then went on
    if state == "hold":  # back where it held
        assert np.linalg.norm(dynamics.tcp_position - start) < 0.003
    assert runner.world.human.meter.peak_n < HAND.transient_limit_n


@pytest.mark.parametrize("keep_height", [True, False])
def test_a_slide_lifted_in_a_reflex_goes_back_down_before_it_slides_on(keep_height):
    """A slide (in free air here, along +x) that a hand lifts trips the reflex (the force is across u) and
    rises while it yields; started again, it first feels its way back down to the height it began at —
    else it slides on higher, as a held item would over its neighbour's rim."""
    config = push_scene(at_s=1e3)  # the human stays away: an upward 40 N on the Franka Hand lifts it
    runner = new_runner(config)
    data, hand = runner.world.data, runner.world.model.body("hand").id
    runner.hold(0.2)
    z0 = float(runner.controller.dynamics.tcp_position[2])
    slide = contact_motion_from_config(np.array([1.0, 0.0, 0.0]), config.planning, threshold_n=10.0,
                                       max_travel_m=0.06, name="slide", keep_height=keep_height)
    start = runner.world.time_s

    def lift():  # every tick, the reflex's too
        data.xfrc_applied[hand, 2] = 30.0 if 0.5 <= runner.world.time_s - start < 0.56 else 0.0

    runner.tick_hooks.append(lift)
    event = runner.execute(slide)
    assert runner.reflexes and runner.reflexes[0].motion == "slide"
    assert event.outcome is MotionOutcome.FAILED  # no contact in free air: it went its whole travel
    height = float(runner.controller.dynamics.tcp_position[2]) - z0
    if keep_height:
        assert abs(height) < 0.004, f"{height * 1000:.1f} mm off the slide's height"
    else:
        assert height > 0.006, f"lifted only {height * 1000:.1f} mm: the test shows nothing"


def test_a_slide_expects_its_own_contact_force_but_not_one_across_it():
    """The reflex's discrimination during a contact-detection motion: the force along u is expected up to
    the threshold plus the margin, a force across it is held to reflex_force_n."""
    runner = new_runner(push_scene())
    controller = runner.controller
    observer = controller.reflex_observer
    u = np.array([[1.0], [0.0], [0.0]])
    jacobian = controller.dynamics.tcp_jacobian

    def level_for(force):  # the residual a TCP force would give: tau_ext = -J^T F_ext
        wrench = np.zeros(6)
        wrench[:3] = force
        observer.residual = -jacobian.T @ wrench
        return controller.reflex_level(u, 10.0 + 30.0)

    assert level_for([15.0, 0.0, 0.0]) < 0.5  # the slide's own contact
    assert level_for([38.0, 0.0, 0.0]) < 1.0
    assert level_for([45.0, 0.0, 0.0]) >= 1.0  # over the per-motion bound
    assert level_for([10.0, 22.0, 0.0]) >= 1.0  # across u
    level_for([25.0, 0.0, 0.0])
    assert controller.reflex_level() >= 1.0  # no motion expecting it: 25 N trips the plain test


def test_ssm_scales_a_motions_clock_to_keep_its_peak_under_the_allowed_speed():
    assert ssm_scale(0.1, 0.4) == pytest.approx(0.25)
    assert ssm_scale(0.0, 0.4) == 0.0
    assert ssm_scale(0.5, 0.4) == 1.0 and ssm_scale(math.inf, 0.4) == 1.0
    assert ssm_scale(0.1, 0.0) == 1.0 and ssm_scale(0.0, 0.0) == 0.0  # at rest: only "stopped" counts


def test_the_protective_separation_distance_is_iso_ts_15066s_for_this_cell():
    """S_p = v_h (T_r + T_s) + v_r T_r + S_s + C + Z: T_r the monitor's 0.1 s and a frame of the camera's
    latency, T_s the stop's ramp (0.1 s, or v_r / 2 m/s^2 above 0.2 m/s) and the arm's 0.05 s of lag, S_s
    = v_r (ramp / 2 + lag); the allowed speed inverts it."""
    config = parse_scenario({})
    model = separation_model(config)
    reaction = 0.1 + 1 / 30
    assert model.reaction_s == pytest.approx(reaction)
    assert model.stopping_s(0.1) == pytest.approx(0.15) and model.stopping_s(0.5) == pytest.approx(0.3)
    at_rest = 1.6 * (reaction + 0.15) + 0.09 + 0.02
    assert model.protective_separation_m(0.0) == pytest.approx(at_rest)
    fast = 1.6 * (reaction + 0.3) + 0.5 * reaction + 0.5 * (0.125 + 0.05) + 0.11
    assert model.protective_separation_m(0.5) == pytest.approx(fast)
    for speed in (0.1, 0.5, 1.2):
        assert model.allowed_speed_m_per_s(model.protective_separation_m(speed)) == pytest.approx(speed, abs=2e-4)
    assert model.allowed_speed_m_per_s(at_rest - 0.01) == 0.0
    assert math.isinf(model.allowed_speed_m_per_s(math.inf))
    slower = separation_model(parse_scenario({"safety": {"monitor_rate_hz": 5.0}}))
    assert slower.protective_separation_m(0.0) == pytest.approx(at_rest + 1.6 * 0.1)


def test_pfl_caps_the_speed_at_the_transient_contact_speed_of_the_hand_and_the_lower_arm():
    """ISO/TS 15066 Annex A with the Panda's moving mass (16.8 kg in our model, m_R = M/2 + a 0.25 kg item):
    the hand's 280 N and the lower arm's 320 N transient limits allow 1.36 and 1.26 m/s; the cap is the lower."""
    from cobot_fill import iso_ts_15066 as iso
    from cobot_fill.control.dynamics import PandaDynamics
    from cobot_fill.task.safety import pfl_speed_m_per_s

    moving = PandaDynamics().moving_mass_kg
    assert moving == pytest.approx(16.8, abs=0.05)
    robot = iso.robot_effective_mass_kg(moving, 0.25)
    assert iso.transient_speed_limit_m_per_s(iso.HAND, robot) == pytest.approx(1.365, abs=0.005)
    assert iso.transient_speed_limit_m_per_s(iso.LOWER_ARM, robot) == pytest.approx(1.255, abs=0.005)
    assert pfl_speed_m_per_s(parse_scenario({}), moving) == pytest.approx(1.255, abs=0.005)
    # E = F^2 / 2k = mu v^2 / 2: at that speed the lower arm's spring meets exactly its transient limit.
    mu = 1.0 / (1.0 / iso.LOWER_ARM.mass_kg + 1.0 / robot)
    v = iso.transient_speed_limit_m_per_s(iso.LOWER_ARM, robot)
    assert math.sqrt(mu * iso.LOWER_ARM.spring_n_per_m) * v == pytest.approx(iso.LOWER_ARM.transient_limit_n)


@pytest.mark.parametrize("lag_s", [None, 0.0])
def test_the_arm_stops_within_the_stopping_time_and_distance_ssm_assumes(lag_s):
    """A free motion at full speed told to stop (the monitor's scale 0): the TCP comes to rest (below 5 cm/s)
    within T_s of S_p at the motion's peak speed and travels at most S_s past the stop's start. The ramp alone
    (no lag term) is not enough: the arm lags its target."""
    safety = {} if lag_s is None else {"ssm_stop_lag_s": lag_s}
    config = parse_scenario({"scene": {"items": {"count": 0}}, "safety": safety})
    runner = new_runner(config)
    start = runner.target
    model = separation_model(config)
    stop_at = {"t": None}
    runner.speed_check = lambda: 1.0 if stop_at["t"] is None else 0.0
    dynamics, world = runner.controller.dynamics, runner.world
    log = []

    def watch():
        speed = float(np.linalg.norm(dynamics.tcp_jacobian[:3] @ world.robot.read_state().dq))
        if stop_at["t"] is None and speed > 0.4:
            stop_at["t"], stop_at["p"], stop_at["v"] = world.time_s, dynamics.tcp_position.copy(), speed
        if stop_at["t"] is not None:
            travel = float(np.linalg.norm(dynamics.tcp_position - stop_at["p"]))
            log.append((world.time_s - stop_at["t"], speed, travel))

    goal = start.position + np.array([0.0, 0.45, -0.2])
    runner.config = config.model_copy(update={"safety": config.safety.model_copy(update={"pause_timeout_s": 1.0})})
    motion = PointToPointMotion(goal, start.rotation, config.planning)
    runner.execute(motion, on_tick=watch)
    log = np.array(log)
    moving = log[log[:, 1] > 0.05]
    stopped_after = moving[-1, 0] if len(moving) else 0.0
    travelled = log[:, 2].max()
    peak = motion.peak_speed_m_per_s
    fits = bool(stopped_after <= model.stopping_s(peak) and travelled <= model.stopping_distance_m(peak))
    assert fits is (lag_s is None), (stopped_after, travelled, stop_at["v"])


#: A monitor at the camera's 30 Hz and a quicker stop: S_p at rest 1.6 (1/30 + 1/30 + 0.08) + 0.11 = 0.345 m,
#: so that a hand slowing or stopping the arm at home is still in the camera's view.
FAST_MONITOR = {"monitor_rate_hz": 30.0, "pause_ramp_s": 0.05, "ssm_stop_lag_s": 0.03,
                "stop_deceleration_m_per_s2": 5.0}


def _monitor_with_hand_at(separation_m):
    """A monitor over a still arm with the human's hand held (by his own servo) ``separation_m`` from the
    arm's surface, beyond the TCP and off the box's floor, in the camera's view: what separation and scale
    does it see? The presence zone is the box's inner floor alone (margin 0), so separation monitoring acts
    by itself."""
    config = parse_scenario({"scene": {"items": {"count": 0}}, "safety": {"monitor_margin_m": 0.0, **FAST_MONITOR},
                             "human": {"enabled": True}})
    runner = new_runner(config)
    world, controller = runner.world, runner.controller
    tcp = controller.dynamics.tcp_position
    reach = separation_m + config.safety.ssm_robot_radius_m + HAND.radius_m + HAND.half_length_m
    out = np.array([1.0, -1.0, 0.0]) / math.sqrt(2.0)  # towards +x and -y: off the box's floor, in view
    centre = tcp + reach * out
    grip = centre - [0.0, 0.0, HAND.radius_m + 0.005]
    human = world.human
    human._yaw = math.pi / 4  # fingers pointing back at the arm
    human.body.hand.place(grip, [math.cos(math.pi / 8), 0.0, 0.0, math.sin(math.pi / 8)])
    human._position = grip.copy()
    runner.hold(0.5)
    origin, rotation = world.site_pose("box_frame")
    box = np.eye(4)
    box[:3, :3], box[:3, 3] = rotation, origin
    perception = SimpleNamespace(last_box=SimpleNamespace(box_in_robot=box))
    monitor = PresenceMonitor(config, world, controller, perception)
    scale = monitor()
    return monitor, scale, runner


@pytest.mark.parametrize("separation", [0.42, 0.3])
def test_ssm_slows_the_arm_where_the_separation_allows_less_than_its_speed_and_stops_it_within_s_p(separation):
    """With :data:`FAST_MONITOR`, the hand 0.42 m from the arm's surface: S_p allows about 0.3 m/s, less than
    the motion's peak; the motion runs slowed all along, its speed at every look within what that look
    allowed. At 0.3 m, inside S_p of a robot at rest (0.345 m): stopped."""
    monitor, _, runner = _monitor_with_hand_at(separation)
    assert not monitor.paused  # not in the box area: separation monitoring alone
    assert monitor.separation_m == pytest.approx(separation, abs=0.04)
    allowed = monitor.ssm.allowed_speed_m_per_s(monitor.separation_m)
    runner.speed_check = monitor
    monitor.motion_speed = lambda: 0.0 if runner.motion is None else runner.motion.peak_speed_m_per_s
    dynamics = runner.controller.dynamics
    goal = dynamics.tcp_position + [-0.12, 0.12, 0.0]  # away from the hand
    if allowed > 0:
        event = runner.execute(PointToPointMotion(goal, dynamics.tcp_rotation.copy(), runner.config.planning))
        assert event.outcome is MotionOutcome.REACHED
        assert runner.slowed_s > 0.5 * event.duration_s
        looks = [look for look in monitor.looks if look.speed_m_per_s > 0]
        assert looks and all(look.speed_m_per_s <= look.allowed_m_per_s + 1e-9 for look in looks)
    else:
        runner.config = runner.config.model_copy(update={"safety": runner.config.safety.model_copy(
            update={"pause_timeout_s": 2.0})})
        event = runner.execute(PointToPointMotion(goal, dynamics.tcp_rotation.copy(), runner.config.planning))
        assert event.outcome is MotionOutcome.FAILED and "paused" in event.reason
        assert np.linalg.norm(dynamics.tcp_position - goal) > 0.165  # it never went
        assert runner.stops[-1][2] == "timed out"


@pytest.mark.parametrize("safety_camera", [True, False])
def test_the_safety_camera_sees_the_co_worker_standing_at_the_bench_where_the_top_camera_does_not(safety_camera):
    """His hand at rest (0.55, 0.78, 0.30), 0.8 m from the arm, lies outside the top camera's view: the
    separation is measured in the safety camera's frames over the whole cell, within 3 cm of the true one
    (his capsules' surface to the arm's), and slows the arm; without that camera the monitor sees nobody."""
    from cobot_fill.perception.presence import skeleton_distance

    config = parse_scenario({"scene": {"items": {"count": 0}, "safety_camera": {"enabled": safety_camera}},
                             "human": {"enabled": True}})
    runner = new_runner(config)
    runner.hold(0.3)
    world, controller = runner.world, runner.controller
    origin, rotation = world.site_pose("box_frame")
    box = np.eye(4)
    box[:3, :3], box[:3, 3] = rotation, origin
    perception = SimpleNamespace(last_box=SimpleNamespace(box_in_robot=box))
    monitor = PresenceMonitor(config, world, controller, perception, motion_speed=lambda: 1.0)
    scale = monitor()
    radii = np.repeat([region.radius_m for region in (HAND, FOREARM)], 3)
    truth = float((skeleton_distance(world.human.capsule_points(), controller.dynamics.skeleton()) - radii).min()
                  - config.safety.ssm_robot_radius_m)
    assert 0.6 < truth < 1.0
    if safety_camera:
        assert monitor.separation_m == pytest.approx(truth, abs=0.03)
        assert 0.0 < scale < 1.0  # slowed, not stopped
        assert monitor.looks and monitor.looks[-1].allowed_m_per_s < 1.0
    else:
        assert math.isinf(monitor.separation_m) and scale == 1.0 and not monitor.looks
    world.close()


@pytest.mark.parametrize("allowed", [0.1, 1.5, 0.0])
def test_the_ssm_margin_check_fails_a_look_that_lets_the_arm_run_too_fast_for_the_true_separation(allowed):
    """The judge's own check: his hand rests 0.8 m from the arm; a look that lets it run at 0.1 m/s keeps
    S_p (less Z) under the true separation, one that lets it run at 1.5 m/s does not (a monitor that missed
    him), and one that stops it is not judged."""
    config = push_scene(at_s=100.0)  # at rest till then
    runner = new_runner(config)
    runner.hold(0.1)
    world, controller = runner.world, runner.controller
    monitor = SimpleNamespace(look_count=0, frame_time_s=0.0, commanded_m_per_s=0.0)
    judge = SafetyJudge(world, config, controller, monitor)
    world.data.qvel[world.robot._dof_idx] = [0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # the arm turning
    monitor.look_count, monitor.frame_time_s, monitor.commanded_m_per_s = 1, world.time_s, allowed
    judge()
    if allowed == 0.0:
        assert judge.ssm_margin is None
    else:
        margin, _, separation, speed = judge.ssm_margin
        assert 0.6 < separation < 1.0 and speed == allowed
        assert (margin >= 0.0) is (allowed < 1.0), margin
    world.close()


def test_the_reflex_latency_check_fails_a_late_reflex():
    """The judge's own check, on a broken input: a reflex 30 ms after the crossing is not an answer."""
    episode = ContactEpisode("hand", 1.0, 1.5, crossed_s=1.010)
    on_time = [SimpleNamespace(time_s=1.012, cleared_after_s=0.6)]
    late = [SimpleNamespace(time_s=1.040, cleared_after_s=0.6)]
    assert _latency(episode, on_time) == pytest.approx(0.002)
    assert _latency(episode, late) > REFLEX_LATENCY_S
    assert _latency(episode, []) is None
    yielding = [SimpleNamespace(time_s=0.9, cleared_after_s=0.5)]
    assert _latency(episode, yielding) == 0.0


def test_a_reflex_that_ended_before_the_crossing_does_not_answer_it():
    """Only a reflex in progress at the crossing (0: yielding already) or one that begins at or after it
    answers it; one that began and ended before it does not (it used to, from 0.1 s before the contact)."""
    episode = ContactEpisode("hand", 1.0, 1.5, crossed_s=1.010)
    over = [SimpleNamespace(time_s=0.95, cleared_after_s=0.04, outcome="resumed")]  # ended at 0.99
    assert _latency(episode, over) is None
    assert _latency(episode, [*over, SimpleNamespace(time_s=1.013, cleared_after_s=0.5)]) == pytest.approx(0.003)
    assert _latency(episode, [SimpleNamespace(time_s=1.010, cleared_after_s=0.0)]) == 0.0  # the same tick


#: What a run within every limit reports (the inputs of :func:`limit_verdicts`).
GOOD = {"peak_quasi_static_n": {"hand": 139.0, "forearm": 0.0}, "peak_transient_n": {"hand": 279.0, "forearm": 30.0},
        "quasi_static_limit_n": {"hand": 140.0, "forearm": 160.0}, "longest_contact_s": 4.9,
        "unanswered_contacts": 0, "stop_outcomes": ["resumed", "ended", "reflex"], "resumed_after_left_s": [1.4],
        "items_lost": 0}


@pytest.mark.parametrize(("verdict", "change"), [
    ("quasi_static", {"peak_quasi_static_n": {"hand": 141.0, "forearm": 0.0}}),
    ("quasi_static", {"peak_quasi_static_n": {"hand": 0.0, "forearm": 161.0}}),
    ("transient", {"peak_transient_n": {"hand": 281.0, "forearm": 0.0}}),
    ("transient", {"peak_transient_n": {"hand": 0.0, "forearm": 321.0}}),
    ("longest_contact", {"longest_contact_s": 5.1}),
    ("answered", {"unanswered_contacts": 1}),
    ("no_stop_timed_out", {"stop_outcomes": ["resumed", "timed out"]}),
    ("resumed_after_left", {"resumed_after_left_s": [0.2, 1.6]}),
    ("no_item_lost", {"items_lost": 1}),
])
def test_each_verdict_of_within_limits_fails_on_its_own(verdict, change):
    """Every conjunct of SafetyReport.within_limits, shown false by a run that misses it and nothing else."""
    assert all(limit_verdicts(**GOOD).values())
    verdicts = limit_verdicts(**{**GOOD, **change})
    assert [name for name, ok in verdicts.items() if not ok] == [verdict]


def test_the_limits_are_iso_ts_15066s():
    """Table A.2: hand and fingers 140 N, lower arm and wrist 160 N quasi-static; transient twice that."""
    assert {r.name: r.quasi_static_limit_n for r in (HAND, FOREARM)} == {"hand": 140.0, "forearm": 160.0}
    assert (HAND.transient_limit_n, FOREARM.transient_limit_n) == (280.0, 320.0)
    assert limit_verdicts(**{**GOOD, "peak_quasi_static_n": {"hand": 140.0, "forearm": 160.0},
                             "peak_transient_n": {"hand": 280.0, "forearm": 320.0}})["quasi_static"]


def test_the_judge_measures_how_long_a_stop_lasted_after_the_human_left():
    judge = SafetyJudge.__new__(SafetyJudge)
    judge.inside = [[10.0, 12.0], [13.0, 14.5]]
    assert judge.after_left(11.0, 15.7) == pytest.approx(1.2)  # left at 14.5, resumed at 15.7
    assert judge.after_left(20.0, 21.0) == pytest.approx(1.0)  # never in the volume: the whole stop
    assert judge.after_left(11.0, 14.0) is None  # still in it when the motion went on
    assert math.isclose(judge.after_left(9.0, 12.5), 0.5)


def test_a_push_on_the_paused_arm_does_not_deadlock():
    """The case that hung for 800 s: the robot is stopped because it sees the human over the box, he
    presses its hand and waits for the contact to clear. Now the arm yields to him, he takes his hand
    back, and the motion goes on within 1.5 s of his leaving; the item is placed."""
    from cobot_fill.cell import Cell
    from cobot_fill.task.report import build_report

    config = parse_scenario({"scene": {"items": {"count": 1}}, "task": {"item_wait_s": 1.0},
                             "human": {"enabled": True, "actions": [
                                 {"action": "reach_to_robot", "robot_body": "hand", "during": "slide",
                                  "push_m": 0.10, "speed_m_per_s": 0.5}]}})
    task = Cell(config)
    task.run(max_sim_s=200.0)
    report = build_report(task)
    safety = report.safety
    assert safety.contacts, "he never touched the robot"
    assert {c.robot_activity for c in safety.contacts} & {"paused", "reflex"}
    assert safety.longest_contact_s <= 5.0
    assert report.reflexes and all(r.outcome == "resumed" for r in report.reflexes)
    stops = [s for s in safety.stops if s.outcome == "resumed"]
    assert stops and safety.max_stop_after_human_left_s <= 1.5
    assert not any(s.outcome == "timed out" for s in safety.stops)
    assert report.items_placed_robot == 1 and report.placement_success == 1
    # Pushed in its slide, the robot kept the item and re-planned before it let go.
    assert report.failures.get("disturbed", 0) >= 1
    assert any(note.startswith("disturbed: re-planning") for _, _, note in task.record.transitions)
    assert safety.items_lost == 0 and safety.within_limits
    assert task.human.done


def test_exp_safety_draws_valid_timelines_and_its_checks_fail_a_broken_run():
    from cobot_fill.config import load_scenario

    tool = load_tool("exp_safety")
    first, again, other = tool.randomized_actions(3), tool.randomized_actions(3), tool.randomized_actions(4)
    assert first == again and first != other
    config = load_scenario(tool.SCENARIO, [f"human.actions={tool.actions_override(first)}"])
    pushes = [a for a in config.human.actions if a.action == "reach_to_robot"]
    assert pushes and all(a.robot_body in tool.BODIES and a.speed_m_per_s in tool.SPEEDS for a in pushes)
    rests = load_scenario(tool.SCENARIOS["clamping"], [
        f"human.actions={tool.actions_override(tool.randomized_actions(3, 'clamping'))}"]).human.actions
    assert rests and all(a.action == "rest_hand" and 3.0 <= a.stay_s <= 8.0 and a.leave in tool.LEAVES for a in rests)
    given = tool.robot_given("busy_human")
    assert given == (18, 18)  # the belt brings 18; he adds 3 and takes 1 out: the robot has room for 18 of 20
    safety = {"peak_quasi_static_n": {"hand": 80.0, "forearm": 0.0}, "peak_transient_n": {"hand": 150.0,
              "forearm": 0.0}, "unanswered_contacts": 0, "longest_contact_s": 3.0,
              "max_stop_after_human_left_s": 1.2, "timed_out_stops": 0, "items_lost": 0}
    good = {"ok": True, "summary": {"items_placed_robot": 18, "items_in_box": 20, "capacity": 20, "placements": 18,
                                    "placement_success": 18, "torque_within_limits": True, "safety": safety}}
    assert all(tool.acceptance([good], given).values())
    broken = {"ok": True, "summary": {**good["summary"], "safety": {**safety, "peak_quasi_static_n": {
        "hand": 150.0, "forearm": 0.0}, "longest_contact_s": 7.0}}}
    checks = tool.acceptance([good, broken], given)
    assert not checks["quasi-static <= 140 N hand, <= 160 N forearm"] and not checks["no contact over 5 s"]
    assert checks["no item lost"]
    # The box full of the human's items is not the robot's fill, nor are failed placements.
    lazy = {"ok": True, "summary": {**good["summary"], "items_placed_robot": 16, "placement_success": 15,
                                    "placements": 16}}
    fill = [name for name, verdict in tool.acceptance([lazy], given).items() if verdict is False]
    assert len(fill) == 2 and all("robot" in name for name in fill)
    assert not any(tool.acceptance([{"ok": False, "summary": None}], given).values())


# ----- clamping: scenes/clamping.toml (the free motion through a resting hand: tests/test_human.py) -----

@pytest.fixture(scope="module")
def clamping_run():
    """The first 20 s of scenes/clamping.toml: the hand resting on the box's floor at the first start while
    the robot carries its item there."""
    from cobot_fill.cell import Cell
    from cobot_fill.config import load_scenario
    from cobot_fill.paths import scenes_dir
    from cobot_fill.task.report import build_report

    cell = Cell(load_scenario(scenes_dir() / "clamping.toml"))
    try:
        cell.run(max_sim_s=20.0)
        return SimpleNamespace(cell=cell, report=build_report(cell))
    finally:
        cell.close()


def test_the_robot_carrying_an_item_onto_a_resting_hand_is_stopped_by_its_reflex(clamping_run):
    """The motion to the start ends on the hand on the box's floor (the held item on it): the reflex answers
    it, three times, and the motion is given up; the lowering that follows stops on the hand (the item 9 cm
    over the floor) and feels around it; the forces through the item stay well within ISO/TS 15066."""
    report, cell = clamping_run.report, clamping_run.cell
    safety = report.safety
    first = safety.contacts[0]
    assert first.robot_activity == "free_motion" and first.crossed_s is not None and first.answered
    # The robot's hand meets his hand as he lays it down; then the held item presses on it, answered too.
    assert any(c.robot_activity == "free_motion" and "item_0" in c.robot_bodies and c.answered
               for c in safety.contacts)
    assert [r.outcome for r in report.reflexes[:3]] == ["resumed", "resumed", "gave up"]
    assert all(r.motion == "point_to_point" for r in report.reflexes[:3])
    # The lowering stops on his hand, centimetres over the floor (at 3 N: too light for a contact episode).
    stopped = [int(note.split()[3]) for _, _, note in cell.record.transitions
               if note.startswith("the item stopped") and "above the floor" in note]
    assert stopped and min(stopped) > 20
    assert safety.peak_quasi_static_n["hand"] < 0.5 * HAND.quasi_static_limit_n
    assert safety.peak_transient_n["hand"] < 0.5 * HAND.transient_limit_n
    assert safety.unanswered_contacts == 0
    assert any(e.detail.endswith("pressed by the robot") for e in cell.human.events)


def test_the_compiled_skeleton_distance_is_the_nearest_segments_distance():
    """The distance to the skeleton (compiled) against the least of NumPy's distances to each segment, at
    random points (a degenerate segment included), and the known ones for points off a straight arm."""
    from cobot_fill.perception import presence

    skeleton = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.3], [0.0, 0.0, 0.3], [0.4, 0.0, 0.3]])
    points = np.array([[0.1, 0.0, 0.0], [0.2, 0.0, 0.5], [0.6, 0.0, 0.3], [0.0, 0.0, 0.15]])
    np.testing.assert_allclose(presence.skeleton_distance(points, skeleton), [0.1, 0.2, 0.2, 0.0], atol=1e-12)
    rng = np.random.default_rng(1)
    many = rng.uniform(-0.5, 0.8, (1000, 3))
    segments = [presence.segment_distance(many, a, b) for a, b in zip(skeleton[:-1], skeleton[1:], strict=True)]
    np.testing.assert_allclose(presence.skeleton_distance(many, skeleton), np.min(segments, axis=0), rtol=0,
                               atol=1e-12)
    assert presence.skeleton_distance(np.zeros((0, 3)), skeleton).shape == (0,)


def test_the_reports_human_contact_verdict_fails_over_its_limit(clamping_run):
    """The report's human_contact_within_limit can fail: the clamping run's peak is within 140 N, not within
    a limit below it; without a co-worker it holds."""
    from cobot_fill.task.report import human_contact_within_limit

    human = clamping_run.cell.human
    peak = human.peak_contact_force_n
    assert clamping_run.report.human_contact_within_limit and 1.0 < peak < 140.0
    assert human_contact_within_limit(human, 140.0) and not human_contact_within_limit(human, 0.9 * peak)
    assert human_contact_within_limit(None, 0.0)
