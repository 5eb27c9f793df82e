"""Pick, lower, slide-and-release: a real friction grasp that holds, and the paper's per-axis corner slide."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from cobot_fill.cell import new_runner
from cobot_fill.config import parse_scenario
from cobot_fill.planning import MotionOutcome, PointToPointMotion, contact_motion_from_config
from cobot_fill.task.causes import Cause
from cobot_fill.task.primitives import lower_to_surface, move_to, pick, tcp_height_above_item_bottom
from cobot_fill.task.runner import CellRunner
from cobot_fill.task.slide import CLEAR_PADS_M, slide_and_release


def hand_rotation_for_box(runner: CellRunner, box_yaw: float = 0.0) -> np.ndarray:
    """The hand pointing down with its finger axis along the box diagonal (clear of walls and
    neighbours while an item slides)."""
    return pin.exp3(np.array([0.0, 0.0, box_yaw - np.pi / 4])) @ runner.target.rotation


def item_in_hand(world, name="item_0"):
    tcp_p, tcp_r = world.tcp_pose()
    item_p, item_r = world.body_pose(name)
    return tcp_r.T @ (item_p - tcp_p), tcp_r.T @ item_r


def pick_from_conveyor(runner: CellRunner):
    world = runner.world
    items = runner.config.scene.items
    world.step(300)  # let the item settle on the belt
    item_position, _ = world.body_pose("item_0")
    result = pick(runner, item_position, hand_rotation_for_box(runner), item_width_m=items.diameter_m,
                  item_height_m=items.height_m)
    return result


def put_down_in_box(runner: CellRunner, start_xy_b, rotation=None, neighbour_xy_b=None):
    """Pick item_0 from the conveyor and put it down on the box floor at ``start_xy_b`` (in B), the hand
    turned to ``rotation`` (None: as picked), with item_1 standing at ``neighbour_xy_b`` (None: on the
    belt); (box origin, box rotation) in R."""
    assert pick_from_conveyor(runner).ok
    world, config = runner.world, runner.config
    box_frame, box_rotation = world.site_pose("box_frame")
    items = config.scene.items
    if neighbour_xy_b is not None:
        world.set_free_body_pose("item_1", box_frame + box_rotation @ np.array([*neighbour_xy_b, items.height_m / 2]))
    above = 0.05 + tcp_height_above_item_bottom(items.height_m, config.gripper.grasp_depth_m)
    move_to(runner, box_frame + box_rotation @ np.array([*start_xy_b, above]), rotation)
    assert lower_to_surface(runner).ok
    return box_frame, box_rotation


@pytest.fixture(scope="module")
def held():
    """A runner whose hand holds item_0, picked from the conveyor's pick station."""
    config = parse_scenario({"scene": {"items": {"count": 2}}})
    runner = new_runner(config)
    result = pick_from_conveyor(runner)
    assert result.ok, result.cause
    runner.pick_result = result
    return runner


def test_pick_from_the_conveyor_is_a_friction_grasp_that_lifts_the_item(held):
    world = held.world
    events = [(e.motion, e.outcome) for e in held.pick_result.events]
    assert events == [("point_to_point", MotionOutcome.REACHED), ("pick_down", MotionOutcome.CONTACT),
                      ("point_to_point", MotionOutcome.REACHED), ("point_to_point", MotionOutcome.REACHED)]
    state = world.gripper.state()
    assert state.is_grasped
    assert state.width_m == pytest.approx(held.config.scene.items.diameter_m, abs=0.002)
    item_z = world.body_pose("item_0")[0][2]
    assert item_z > held.config.scene.conveyor.height_m + 0.1  # lifted off the belt
    assert world.model.neq == 1  # only the finger coupling: no weld holds the item


def test_the_item_stays_put_in_the_hand_through_a_fast_move_and_a_slide(held):
    runner, world = held, held.world
    offset0, rot0 = item_in_hand(world)
    worst = [0.0, 0.0]

    def watch():
        offset, rot = item_in_hand(world)
        worst[0] = max(worst[0], float(np.linalg.norm(offset - offset0)))
        worst[1] = max(worst[1], float(np.linalg.norm(pin.log3(rot0.T @ rot))))

    start = runner.controller.dynamics.tcp_position.copy()
    goal = start + np.array([0.3, 0.0, 0.0])
    speeds = []
    event = runner.execute(PointToPointMotion(goal, runner.controller.dynamics.tcp_rotation.copy(),
                                              runner.config.planning, max_speed_m_per_s=0.25),
                           on_tick=lambda: (watch(), speeds.append(np.linalg.norm(
                               runner.controller.dynamics.tcp_jacobian[:3] @ world.robot.read_state().dq))))
    assert event.outcome is MotionOutcome.REACHED and event.travel_m == pytest.approx(0.3, abs=0.01)
    assert max(speeds) == pytest.approx(0.25, rel=0.1)
    assert worst[0] < 1e-3 and worst[1] < np.radians(2)

    # Into the box, down onto its floor, then a 10 N slide along -x against the wall.
    box_frame, box_rotation = world.site_pose("box_frame")
    items = runner.config.scene.items
    above = 0.05 + tcp_height_above_item_bottom(items.height_m, runner.config.gripper.grasp_depth_m)
    start_b = np.array([0.10, 0.12, above])
    move_to(runner, box_frame + box_rotation @ start_b)
    lowered = lower_to_surface(runner)
    assert lowered.ok, lowered.cause
    offset0, rot0 = item_in_hand(world)
    worst[:] = [0.0, 0.0]
    motion = contact_motion_from_config(box_rotation @ [-1.0, 0.0, 0.0], runner.config.planning,
                                        threshold_n=runner.config.planning.slide_threshold_n, adapt_stiffness=True)
    event = runner.execute(motion, on_tick=watch)
    assert event.outcome is MotionOutcome.CONTACT and event.contact_axes == ("x",)
    assert worst[0] < 1e-3 and worst[1] < np.radians(2)
    item_b = box_rotation.T @ (world.body_pose("item_0")[0] - box_frame)
    assert item_b[0] == pytest.approx(items.diameter_m / 2, abs=0.002)  # against the x = 0 inner wall


def test_diagonal_slide_into_the_corner_stops_on_both_axes_at_the_walls():
    """The paper's iteration 1 and 6: the item put down at the diagonal start slides towards the corner;
    each axis stops at its wall and the item ends in the corner."""
    config = parse_scenario({"scene": {"items": {"count": 1}}})
    runner = new_runner(config)
    world = runner.world
    box_frame, box_rotation = put_down_in_box(runner, (0.09, 0.09))  # the start subgrid's centre (D = 6)
    u = box_rotation @ (np.array([-1.0, -1.0, 0.0]) / np.sqrt(2))
    result = slide_and_release(runner, u)
    assert result.ok, result.cause
    slide = result.events[0]
    assert slide.outcome is MotionOutcome.CONTACT
    assert set(slide.contact_axes) == {"x", "y"}
    runner.hold(0.3)
    item_b = box_rotation.T @ (world.body_pose("item_0")[0] - world.site_pose("box_frame")[0])
    np.testing.assert_allclose(item_b[:2], [0.03, 0.03], atol=0.003)
    assert not world.gripper.state().is_grasped
    assert world.tcp_pose()[0][2] > box_frame[2] + 0.12  # retreated
    # The retreat's first 2 cm go slowly (the pads slide off the neighbours' sides), then up.
    clear, up = result.events[-2:]
    assert clear.travel_m == pytest.approx(CLEAR_PADS_M, abs=1e-3)
    assert clear.duration_s >= CLEAR_PADS_M / config.planning.clear_pads_speed_m_per_s
    assert up.travel_m == pytest.approx(0.10 - CLEAR_PADS_M, abs=2e-3)


def test_picking_where_there_is_no_item_fails_with_a_cause():
    config = parse_scenario({"scene": {"items": {"count": 0}}})
    runner = new_runner(config)
    result = pick(runner, np.array([0.45, -0.18, 0.03]), runner.target.rotation, item_width_m=0.06,
                  item_height_m=0.06)
    assert not result.ok
    assert result.cause is Cause.GRASP_FAILED and result.cause == "grasp failed"  # the report's string


def test_an_item_slid_in_the_hand_is_told_from_a_start_that_is_blocked():
    """The FSM believes the held item hangs 14 mm higher in the hand than it does (as after a push turned
    it in the fingers): lowered onto the bench it stops 14 mm "above the floor" wherever it is felt for.
    Without ``max_slip_m`` that is a blocked start; with it, the item has slid and stands on the floor.
    An item standing under the start is still a blocked start: the held one stops on its top, 6 cm up."""
    from cobot_fill.task.primitives import put_down

    config = parse_scenario({"scene": {"items": {"count": 2}}})
    runner = new_runner(config)
    world, items = runner.world, config.scene.items
    assert pick_from_conveyor(runner).ok
    floor_tcp_z = tcp_height_above_item_bottom(items.height_m, config.gripper.grasp_depth_m)  # the bench: z = 0
    believed = floor_tcp_z - 0.014

    def put_down_at(xy, **kwargs):
        return put_down(runner, np.array([*xy, floor_tcp_z + 0.1]), runner.target.rotation, floor_tcp_z=believed,
                        max_travel_m=0.2, holding=lambda: world.gripper.state().is_grasped, box_rotation=np.eye(3),
                        step_m=0.0015, tries=16, **kwargs)

    blocked = put_down_at((0.45, -0.18))
    assert not blocked.ok and blocked.cause is Cause.START_POSE_BLOCKED and blocked.slip_m == 0.0
    move_to(runner, runner.controller.dynamics.tcp_position + [0.0, 0.0, 0.05])
    slid = put_down_at((0.45, -0.18), max_slip_m=items.height_m / 2)
    # 14 mm more than the grasp's own few millimetres off its nominal depth: where the TCP stands, the item
    # on the bench.
    assert slid.ok and slid.slip_m >= 0.014
    assert slid.slip_m == pytest.approx(runner.controller.dynamics.tcp_position[2] - believed, abs=0.002)
    assert "slid in the hand" in slid.notes[-1][1]
    assert world.body_pose("item_0")[0][2] == pytest.approx(items.height_m / 2, abs=0.002)  # on the bench
    move_to(runner, runner.controller.dynamics.tcp_position + [0.0, 0.0, 0.1])
    world.set_free_body_pose("item_1", [0.45, -0.05, items.height_m / 2])
    on_top = put_down_at((0.45, -0.05), max_slip_m=items.height_m / 2)
    assert not on_top.ok and on_top.cause is Cause.START_POSE_BLOCKED and on_top.slip_m == 0.0


@pytest.mark.parametrize("bounded", [True, False])
def test_a_light_neighbour_met_at_a_slant_is_pushed_no_further_than_the_slide_bound(bounded):
    """``additions.slide_bound``: the held 6 cm cylinder slides along -x and meets a neighbour 3 cm off its
    line. The neighbour moves at about 1 N, a tenth of the slide's 10 N, so the slide never feels it:
    unbounded, it shoves the neighbour centimetres; bounded 5 mm past the expected contact, the slide
    stops there without a contact and the neighbour has moved millimetres."""
    config = parse_scenario({"scene": {"items": {"count": 2}}})
    runner = new_runner(config)
    world, items = runner.world, config.scene.items
    neighbour = np.array([0.08, 0.15])
    box_frame, box_rotation = put_down_in_box(runner, (0.20, 0.12), neighbour_xy_b=neighbour)

    def in_box(name):
        return box_rotation.T @ (world.body_pose(name)[0] - box_frame)

    held_x = in_box("item_0")[0]
    contact_x = neighbour[0] + np.sqrt(items.diameter_m ** 2 - 0.03 ** 2)  # where the two sides meet
    bound = runner.controller.dynamics.tcp_position + box_rotation @ np.array([contact_x - held_x, 0.0, 0.0])
    result = slide_and_release(runner, box_rotation @ np.array([-1.0, 0.0, 0.0]), axes=box_rotation,
                               bound=bound if bounded else None)
    runner.hold(0.3)
    pushed = float(np.linalg.norm(in_box("item_1")[:2] - neighbour[:2]))
    slide = result.events[0]
    if bounded:
        assert result.ok, result.cause
        assert slide.outcome is MotionOutcome.BOUNDED and slide.bounded_axes == ("x",) and not slide.contact_axes
        assert in_box("item_0")[0] == pytest.approx(contact_x - config.planning.slide_overrun_m, abs=0.002)
        assert pushed < 0.006
    else:
        assert pushed > 0.02



@pytest.mark.parametrize("blocked", [True, False])
def test_a_finger_that_cannot_open_is_told_by_the_hand_it_pushes_and_the_open_hand_is_centred(blocked):
    """The held cylinder, fingers along the box's x, slid -x into a neighbour held by the wall: the leading
    finger's plate meets the neighbour and cannot open. Opening, it pushes the hand off along the fingers
    (the servo's force against the law's stiffness); told from that, the open hand is centred on the item
    (half the opening, away from the blocked finger) before it lifts, and the item stays where it was let
    go (a carton, lifted with a blocked finger pressing its neighbour, was dragged 7-8 mm). With nothing
    beside the finger (the check of the rule: slid to the wall, whose top the plate passes over) the hand
    is not pushed and not moved."""
    config = parse_scenario({"scene": {"items": {"count": 2}}})
    runner = new_runner(config)
    world, items = runner.world, config.scene.items
    along_x = pin.exp3(np.array([0.0, 0.0, -np.pi / 4])) @ hand_rotation_for_box(runner)  # diagonal -> x
    box_frame, box_rotation = put_down_in_box(runner, (0.16, 0.12), along_x,
                                              neighbour_xy_b=(0.031, 0.12) if blocked else None)
    assert abs(runner.controller.dynamics.tcp_rotation[:, 1] @ (box_rotation @ [1.0, 0.0, 0.0])) > 0.99

    def in_box(name):
        return box_rotation.T @ (world.body_pose(name)[0] - box_frame)

    released = []
    runner.tick_hooks.append(lambda: released or world.gripper.grasped or released.append(
        (in_box("item_0"), runner.controller.dynamics.tcp_position.copy())))
    result = slide_and_release(runner, box_rotation @ np.array([-1.0, 0.0, 0.0]), axes=box_rotation)
    assert result.ok and result.events[0].contact_axes == ("x",)
    runner.hold(0.3)
    moved = [e for e in result.events if e.motion == "point_to_point"
             and abs(e.travel_m - config.gripper.release_opening_m / 2) < 0.0015]
    item_at_release, _ = released[0]
    assert float(np.linalg.norm(in_box("item_0")[:2] - item_at_release[:2])) < 0.001
    if blocked:
        # The plate (5 mm) between the two items: the held one stopped a plate's thickness off its neighbour.
        assert in_box("item_0")[0] - in_box("item_1")[0] == pytest.approx(items.diameter_m + 0.005, abs=0.002)
        assert len(moved) == 1  # centred, 5 mm away from the blocked finger
    else:
        assert in_box("item_0")[0] == pytest.approx(items.diameter_m / 2, abs=0.002)
        assert not moved


def test_an_item_measured_wider_than_the_hand_opens_fails_the_pick_without_moving():
    """A hand resting on the waiting item made it measure 139 mm: the pick fails with its cause (the FSM
    retries or gives up) instead of the gripper refusing the width with an exception."""
    runner = new_runner(parse_scenario({"scene": {"items": {"count": 1}}}))
    start = runner.tcp_position.copy()
    result = pick(runner, np.array([0.4, -0.3, 0.03]), runner.tcp_rotation.copy(), item_width_m=0.139,
                  item_height_m=0.06)
    assert not result.ok and result.cause.startswith(Cause.ITEM_TOO_WIDE)
    assert np.allclose(runner.tcp_position, start) and not runner.world.gripper.grasped
