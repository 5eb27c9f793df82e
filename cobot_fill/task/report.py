"""The run report: a pydantic model (:class:`RunReport`, its JSON schema in ``docs/report.schema.json``)
built from the task's record and ground truth (``docs/report.md`` says what every key means).

Ground truth judges, never steers: :class:`~cobot_fill.task.placement_judge.PlacementJudge` (re-exported
here) watches the task's placements and compares where each item settled with the goal the strategy chose;
the functions here count the items in the box at the end. The robot itself only ever saw camera frames.
"""

from __future__ import annotations

from collections import Counter

import numpy as np
from pydantic import Field

from cobot_fill.config.models import ItemKind, ScenarioConfig
from cobot_fill.provenance import Provenance, provenance
from cobot_fill.strategy import BoxGeometry
from cobot_fill.strategy.bound import scenario_bounds
from cobot_fill.strategy.reference_packer import PackResult, fill_vs_greedy, reference_pack
from cobot_fill.strategy.rules import Scoring
from cobot_fill.task import ledger as ledger_mod
from cobot_fill.task.ledger import FaultReport, ItemLedger, fault_report
from cobot_fill.task.place_context import kind_footprints, layering_of, min_gap_cells
from cobot_fill.task.placement_judge import (
    ON_FLOOR_TOLERANCE_M,
    PlacementJudge,
    PlacementResult,
    body_kinds_of,
    tilt_deg,
    true_box_in_robot,
)
from cobot_fill.task.report_models import ReportModel, TorqueDemandReport, torque_demand_of
from cobot_fill.task.safety_judge import SafetyReport, safety_report


class BoundReport(ReportModel):
    """The most of the conveyor's stream that fits the box, by a method that shares nothing with the
    robot's planner (strategy/bound.py; docs/report.md)."""

    items: int = Field(description="items of the stream a packing found holds (all layers)")
    upper_bound: int = Field(description="the most any packing can hold, proven (the stream's length included)")
    method: str = Field(description="how: CP-SAT on rectangles, the discs' best row pattern, layers")
    optimal: bool = Field(description="items is proven the most (it meets upper_bound)")
    solver_upper_bound: int | None = Field(description="CP-SAT's own bound on one layer (None: no solver)")
    area_bound: int = Field(description="the most items, smallest first, whose areas fit the floor's")
    density_bound: int | None = Field(description="equal discs: floor(pi/sqrt(12) x floor / disc) (None: not discs)")
    oler_bound: int | None = Field(description="equal discs: Oler's rigorous bound on one layer (None: not discs)")
    per_layer: list[int] = Field(description="items per layer")
    layers: int
    clearance_m: float = Field(description="the finger plates' gap it leaves between items [m] (0: the geometric "
                                           "bound)")
    solve_time_s: float = Field(description="wall time of the solve [s]")


def bound_report(bound) -> BoundReport:
    return BoundReport(items=bound.items, upper_bound=bound.upper_bound, method=bound.method, optimal=bound.optimal,
                       solver_upper_bound=bound.solver_upper_bound, area_bound=bound.area_bound,
                       density_bound=bound.density_bound, oler_bound=bound.oler_bound,
                       per_layer=list(bound.per_layer), layers=bound.layers, clearance_m=bound.clearance_m,
                       solve_time_s=bound.solve_time_s)


class LayerReport(ReportModel):
    """One layer of a box filled in layers (``task.max_layers``)."""

    layer: int = Field(description="0: the floor")
    placements: int = Field(description="placements planned on it")
    placement_success: int
    items_in_box: int = Field(description="ground truth at the end: items inside the box whose bottom is on this "
                                          "layer (its height / the lowest item's, rounded)")
    bound_items: int = Field(description="the geometric bound's items on this layer (BoundReport.per_layer)")
    fill_vs_bound: float | None = Field(description="items_in_box / bound_items (None: no bound)")
    compactness: float = Field(description="the footprints' area of the items on this layer / the inner floor's")
    greedy_items: int = Field(description="items the greedy reference packer (Alg. 1 on a perfect grid) puts on it")
    fill_vs_greedy: float | None = Field(description="items_in_box / greedy_items (None: none)")


class CycleTimes(ReportModel):
    mean: float | None
    max: float | None
    per_item: list[float] = Field(description="sim seconds from the start of each completed iteration to its end")


class PauseReport(ReportModel):
    count: int = Field(description="pauses for someone in the box area")
    paused_motion_s: float = Field(description="sim time motions spent stopped (presence or separation) [s]")
    slowed_motion_s: float = Field(description="sim time motions spent slowed by separation monitoring [s]")
    monitor_frames: int


class ReflexReport(ReportModel):
    time_s: float
    motion: str
    level: float
    outcome: str
    cleared_after_s: float
    released_after_s: float = Field(default=0.0, description="how long the spring took to let go, its torque "
                                                             "falling within the torque-rate limit [s] (one tick: "
                                                             "at once)")
    release_peak_nm: float = Field(default=0.0, description="the largest joint torque the spring held at the trip: "
                                                            "what letting go in one tick would ask [N m]")


class HumanEventReport(ReportModel):
    time_s: float
    action: str
    detail: str


class WallTimeSplit(ReportModel):
    """Where the wall time went [s]."""

    physics: float
    control: float
    render: float
    perception: float
    strategy: float
    human: float = Field(default=0.0, description="the simulated co-worker: his script, his hand's servo and "
                                                  "what he feels (0 without him)")
    other: float


class InjectedErrorReport(ReportModel):
    """The errors one iteration's perception was given on purpose (``perception.error``)."""

    iteration: int = Field(description="the draw's index (one per iteration begun, retried picks included)")
    box_dxy_m: tuple[float, float] = Field(description="offset of the detected box pose along R's x, y [m]")
    box_dyaw_rad: float = Field(description="offset of the detected box yaw, about its centre [rad]")
    marker_dxy_m: tuple[float, float] = Field(description="offset of the pick pose along R's x, y [m]")
    flipped_cells: int = Field(description="grid cells whose belief the strategy saw flipped")


class RunReport(ReportModel):
    """Everything a run reports (``cobot-fill run --report``); ``docs/report.md`` explains each key."""

    scenario: str
    seed: int
    end_reason: str
    mode: str
    items_placed_robot: int = Field(description="items the robot released in the box")
    items_placed_human: int
    items_removed_human: int
    items_passed_on: int = Field(default=0, description="items the robot let go on the belt for it to carry on: "
                                                        "no place in the box for them, one for another kind "
                                                        "(additions.pass_unfit_items), or not picked in "
                                                        "task.max_retries tries (additions.pass_unpickable_items)")
    items_in_box: int = Field(description="ground truth at the end: centres inside the inner rectangle")
    items_upright: int = Field(description="... of which standing on the floor, tilted < task.placement_max_tilt_deg")
    stream_items_in_box: int = Field(default=0, description="... of which the conveyor's (the stream's; not the "
                                                            "human's nor those in the box at the start)")
    bound: BoundReport | None = Field(default=None, description="the most of the stream the box holds: the "
                                                                "geometric bound (strategy/bound.py)")
    gripper_bound: BoundReport | None = Field(default=None, description="... with the finger plates' clearance "
                                                                        "the Franka Hand needs: what the gripper "
                                                                        "costs")
    fill_vs_bound: float | None = Field(default=None, description="stream_items_in_box / bound.items (None: an "
                                                                  "empty stream); never above 1")
    fill_vs_gripper_bound: float | None = Field(default=None, description="stream_items_in_box / "
                                                                          "gripper_bound.items")
    capacity: int = Field(description="the geometric bound's items (bound.items): the most of the stream the box "
                                      "holds")
    fill_ratio: float = Field(description="items_in_box / capacity (the human's items counted: may pass 1)")
    compactness: float = Field(description="the footprints' area of the items in the box / (the inner floor's x "
                                           "the layers they stand on): the mean area fraction of the layers used")
    greedy_items: int = Field(default=0, description="items of the stream the greedy reference packer (our Alg. 1 on "
                                                     "a perfect grid, strategy/reference_packer.py) places")
    fill_vs_greedy: float | None = Field(default=None, description="items_in_box / greedy_items (None: none): our "
                                                                   "execution against our own planner")
    placement_success: int = Field(description="placements that succeeded (see PlacementResult.success)")
    placement_success_ratio: float | None = Field(description="placement_success / placements (None: none)")
    slides_bounded: int = Field(default=0, description="placements whose slide stopped at its travel bound on "
                                                       "some axis (PlacementResult.slide_bounded_axes)")
    layers: list[LayerReport] = Field(default=[], description="fill and placement success per layer (a box filled "
                                                              "in layers; empty on one layer)")
    placements: list[PlacementResult]
    items: ItemLedger = Field(description="every item the run created: where it is at the end (ground truth) and "
                                          "the events that took it there (task/ledger.py)")
    faults: FaultReport = Field(description="faults injected ([faults]) and what the robot saw of them "
                                            "(docs/faults.md)")
    placement_failures: dict[str, int] = Field(description="failed placements by kind of cause")
    failures: dict[str, int] = Field(description="every failure the FSM met, by cause, recovered ones included")
    cycle_time_s: CycleTimes
    sim_time_s: float
    wall_time_s: float
    real_time_factor: float | None
    wall_time_split_s: WallTimeSplit
    peak_place_force_n: float = Field(description="largest contact force of the held item with the box and the "
                                                  "other items while placing, from the simulator's contacts "
                                                  "(ground truth; task/place_force_judge.py) [N]")
    peak_place_force_estimate_n: float = Field(default=0.0, description="largest |F_ext| of the robot's observer "
                                                                        "over the same ticks: what the robot "
                                                                        "knew of that force [N]")
    peak_human_contact_force_n: float | None = Field(description="None without a human")
    human_contact_ticks: int
    human_contact_within_limit: bool
    human_events: list[HumanEventReport]
    pauses: PauseReport
    reflexes: list[ReflexReport]
    reorganized_xy_m: list[tuple[float, float]]
    fsm_time_s: dict[str, float]
    phase_time_s: dict[str, float] = Field(default={}, description="sim time of the run by phase of the cycle "
                                                                   "(to_pick, pick_descent, grasp, lift, look, "
                                                                   "to_start, put_down, slide, release, retreat, "
                                                                   "home, wait_for_item, other; docs/performance.md)"
                                                                   " [s]")
    torque_demand: TorqueDemandReport = Field(description="the impedance law's torque over every tick of the run, "
                                                          "collision reflexes included")
    safety: SafetyReport
    camera_renders: int
    perception_errors: list[InjectedErrorReport] = Field(
        description="the errors injected into perception, per iteration (empty when perception.error is off)")
    config: ScenarioConfig
    provenance: Provenance | None = Field(default=None, description="what made the run: versions, platform, git "
                                                                    "commit, the config's hash (None in a report "
                                                                    "from before provenance was recorded)")

    def summary(self) -> dict[str, object]:
        """The headline figures, for the CLI's summary."""
        return {
            "scenario": self.scenario, "seed": self.seed, "end_reason": self.end_reason,
            "items_placed_robot": self.items_placed_robot, "items_placed_human": self.items_placed_human,
            "items_passed_on": self.items_passed_on,
            "items_in_box": self.items_in_box, "items_upright": self.items_upright, "capacity": self.capacity,
            "fill_ratio": self.fill_ratio, "fill_vs_bound": self.fill_vs_bound,
            "fill_vs_gripper_bound": self.fill_vs_gripper_bound,
            "placement_success": f"{self.placement_success} of {len(self.placements)}",
            "failures": self.failures, "cycle_time_mean_s": self.cycle_time_s.mean, "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s, "real_time_factor": self.real_time_factor,
            "peak_place_force_n": self.peak_place_force_n,
            "peak_place_force_estimate_n": self.peak_place_force_estimate_n,
            "torque_demand_peak": max(self.torque_demand.peak_ratio, default=0.0),
            "torque_rate_demand_peak": max(self.torque_demand.peak_rate_ratio, default=0.0),
            "torque_within_limits": self.torque_demand.within_limits,
            "peak_human_contact_force_n": self.peak_human_contact_force_n,
            "pauses": self.pauses.count, "reflexes": len(self.reflexes),
        }

    def summary_text(self) -> str:
        rows = self.summary()
        width = max(len(k) for k in rows)
        return "\n".join(f"  {k:<{width}}  {v:.3f}" if isinstance(v, float) else f"  {k:<{width}}  {v}"
                         for k, v in rows.items())


def stream_bounds(config: ScenarioConfig) -> tuple[BoundReport, BoundReport]:
    """The geometric and the gripper's bound of the conveyor's stream in the box (strategy/bound.py)."""
    geometric, hand = scenario_bounds(config)
    return bound_report(geometric), bound_report(hand)


def capacity(config: ScenarioConfig) -> int:
    """The most of the conveyor's stream the box holds: the geometric bound's items."""
    return scenario_bounds(config)[0].items


def items_in_box(world, config: ScenarioConfig) -> tuple[int, int, float]:
    """Ground truth: (items inside the box's inner rectangle, of which upright on the floor — in a layered
    box, upright on any layer —, the compactness: their footprints' area over the inner floor's times the
    layers they stand on)."""
    inside = upright = 0
    area = 0.0
    box = BoxGeometry.from_config(config.scene.box)
    found = _items_inside(world, config)
    for _, kind, _, bottom, tilt in found:
        inside += 1
        area += kind.area_m2
        on_surface = config.layered or abs(bottom) <= ON_FLOOR_TOLERANCE_M
        upright += int(tilt < config.task.placement_max_tilt_deg and on_surface)
    layers = len({_layer_of(bottom, config) for *_, bottom, _ in found}) or 1
    return int(inside), int(upright), area / (box.area_m2 * layers)


def stream_items_in_box(world, config: ScenarioConfig) -> int:
    """Ground truth: the conveyor's items (the stream's) inside the box at the end."""
    stream = set(world.item_names()[:config.scene.items.count])
    return sum(name in stream for name, *_ in _items_inside(world, config))


def _layer_of(bottom_m: float, config: ScenarioConfig) -> int:
    """The layer an item whose bottom stands ``bottom_m`` over the floor is on (in lowest items' heights)."""
    return max(0, round(bottom_m / config.scene.items.min_height_m)) if config.layered else 0


def _items_inside(world, config: ScenarioConfig) -> list[tuple[str, ItemKind, np.ndarray, float, float]]:
    """Ground truth: (body, kind, centre in B, its bottom's height over the floor [m], tilt [deg]) of each
    item inside the box's inner rectangle, below the highest the items may reach."""
    box_in_robot = true_box_in_robot(world)
    box = BoxGeometry.from_config(config.scene.box)
    found = []
    for name, kind in zip(world.item_names(), body_kinds_of(world, config), strict=True):
        position, item_rotation = world.body_pose(name)
        local = BoxGeometry.to_box(position, box_in_robot)
        h = kind.height
        top = config.stack_height_m if config.layered else h
        if box.contains(local) and local[2] < top:
            found.append((name, kind, local, float(local[2]) - h / 2, tilt_deg(box_in_robot, item_rotation)))
    return found


def layer_reports(world, config: ScenarioConfig, placements: list[PlacementResult], greedy: PackResult,
                  bound: BoundReport) -> list[LayerReport]:
    """Fill and placement success per layer (empty on one layer): an item in the box is on the layer its
    bottom's height over the floor, in lowest items' heights, rounds to."""
    if not config.layered:
        return []
    found = _items_inside(world, config)
    in_box = Counter(_layer_of(bottom, config) for *_, bottom, _ in found)
    area = Counter()
    for _, kind, _, bottom, _ in found:
        area[_layer_of(bottom, config)] += kind.area_m2
    greedy_on = Counter(greedy.layers)
    floor = BoxGeometry.from_config(config.scene.box).area_m2
    reports = []
    for layer in range(config.task.max_layers):
        planned = [p for p in placements if p.layer == layer]
        inside, wanted = in_box.get(layer, 0), greedy_on.get(layer, 0)
        bounded = bound.per_layer[layer] if layer < len(bound.per_layer) else 0
        reports.append(LayerReport(layer=layer, placements=len(planned),
                                   placement_success=sum(p.success for p in planned), items_in_box=inside,
                                   bound_items=bounded, fill_vs_bound=inside / bounded if bounded else None,
                                   compactness=area.get(layer, 0.0) / floor,
                                   greedy_items=wanted, fill_vs_greedy=inside / wanted if wanted else None))
    return reports


def greedy_pack(config: ScenarioConfig) -> PackResult:
    """The greedy reference packer's fill of the conveyor's stream in the box (the strategy's footprints)."""
    catalogue, box = config.scene.items.item_kinds, BoxGeometry.from_config(config.scene.box)
    res = config.perception.grid_resolution_m
    kinds = config.scene.items.stream(config.seed)
    footprints = kind_footprints(config)
    stream = [footprints[k] for k in kinds]
    layered = dict(layering=layering_of(config), item_heights_m=[catalogue[k].height for k in kinds]) \
        if config.layered else {}
    return reference_pack(stream, box=box, resolution=res, rule=config.strategy.rule,
                          scoring=Scoring(min_gap_cells=min_gap_cells(config)),
                          pass_misfits=config.additions.pass_unfit_items, **layered)


def human_contact_within_limit(human, limit_n: float) -> bool:
    """The report's ``human_contact_within_limit``: no co-worker, or the largest robot-human contact force
    (all regions together, ground truth) below ``limit_n`` [N]."""
    return human is None or human.peak_contact_force_n < limit_n


def with_forces(placements: list[PlacementResult], force_judge) -> list[PlacementResult]:
    """The placements with the peaks of the force on their items (task/place_force_judge.py)."""
    out = []
    for p in placements:
        force = force_judge.by_iteration.get(p.iteration)
        out.append(p if force is None else p.model_copy(update={"peak_contact_force_n": force.contact_n,
                                                                "peak_force_estimate_n": force.estimate_n}))
    return out


def wall_time_split(task) -> WallTimeSplit:
    """Where the run's wall time went [s]: physics (mj_step), control (state -> torque), rendering
    (frames and their noise), perception, strategy, the simulated co-worker, and the rest (motions, FSM,
    gripper, belt, bookkeeping)."""
    world = task.world
    split = {"physics": world.physics_time_s, "control": task.runner.controller_time_s,
             "render": sum(camera.render_time_s + camera.depth_render_time_s for camera in world.cameras),
             "perception": task.perception_time_s, "strategy": task.strategy_time_s, "human": world.human_time_s}
    split["other"] = max(task.wall_time_s - sum(split.values()), 0.0)
    return WallTimeSplit(**split)


def torque_demand_report(task) -> TorqueDemandReport:
    impedance = task.runner.controller.impedance
    return torque_demand_of(impedance.demand, impedance.config.torque_rate_limit_nm_per_s)


def build_report(task) -> RunReport:
    """The report of a run (a :class:`cobot_fill.cell.Cell`: the FSM's record, the world's ground truth and
    the judges), run or stopped."""
    config, record, world, human = task.config, task.record, task.world, task.human
    inside, upright, area_fraction = items_in_box(world, config)
    bound, gripper_bound = stream_bounds(config)
    cap = bound.items
    from_stream = stream_items_in_box(world, config)
    greedy = greedy_pack(config)
    placements = with_forces(task.judge.finish(), task.force_judge)
    succeeded = sum(p.success for p in placements)
    placement_failures = Counter(p.failure for p in placements if p.failure is not None)
    cycle_times = [it.end_s - it.start_s for it in record.iterations if it.end_s > 0.0]
    monitor = task.monitor
    return RunReport(
        scenario=config.name, seed=config.seed, end_reason=record.end_reason, mode=config.task.mode,
        items_placed_robot=record.placed,
        items_placed_human=human.items_added if human is not None else 0,
        items_removed_human=human.items_removed if human is not None else 0, items_passed_on=record.passed_on,
        items_in_box=inside, items_upright=upright, stream_items_in_box=from_stream, bound=bound,
        gripper_bound=gripper_bound, fill_vs_bound=from_stream / bound.items if bound.items else None,
        fill_vs_gripper_bound=from_stream / gripper_bound.items if gripper_bound.items else None,
        capacity=cap, fill_ratio=inside / cap if cap else 0.0,
        compactness=area_fraction, greedy_items=greedy.placed,
        fill_vs_greedy=fill_vs_greedy(inside, greedy) if greedy.placed else None,
        placement_success=succeeded, placement_success_ratio=succeeded / len(placements) if placements else None,
        slides_bounded=sum(bool(p.slide_bounded_axes) for p in placements),
        layers=layer_reports(world, config, placements, greedy, bound),
        placements=placements, items=item_ledger(task, placements), faults=fault_report(task),
        placement_failures=dict(sorted(placement_failures.items())),
        failures=dict(sorted(record.failures.items())),
        cycle_time_s=CycleTimes(mean=float(np.mean(cycle_times)) if cycle_times else None,
                                max=float(np.max(cycle_times)) if cycle_times else None, per_item=cycle_times),
        sim_time_s=world.time_s, wall_time_s=task.wall_time_s,
        real_time_factor=world.time_s / task.wall_time_s if task.wall_time_s > 0 else None,
        wall_time_split_s=wall_time_split(task), peak_place_force_n=task.force_judge.peak_contact_n,
        peak_place_force_estimate_n=task.force_judge.peak_estimate_n,
        peak_human_contact_force_n=human.peak_contact_force_n if human is not None else None,
        human_contact_ticks=human.contact_ticks if human is not None else 0,
        human_contact_within_limit=human_contact_within_limit(human, config.safety.human_contact_limit_n),
        human_events=[] if human is None else [HumanEventReport(time_s=e.time_s, action=e.action, detail=e.detail)
                                               for e in human.events],
        pauses=PauseReport(count=0 if monitor is None else len(monitor.pauses), paused_motion_s=task.runner.paused_s,
                           slowed_motion_s=task.runner.slowed_s,
                           monitor_frames=0 if monitor is None else monitor.frames),
        reflexes=[ReflexReport(time_s=r.time_s, motion=r.motion, level=r.level, outcome=r.outcome,
                               cleared_after_s=r.cleared_after_s, released_after_s=r.released_after_s,
                               release_peak_nm=r.release_peak_nm) for r in record.reflexes],
        reorganized_xy_m=[(float(x), float(y)) for x, y in record.reorganized_xy],
        fsm_time_s=dict(sorted(record.state_time_s.items())),
        phase_time_s=dict(sorted(task.runner.phase.times().items())),
        torque_demand=torque_demand_report(task), safety=safety_report(task), camera_renders=world.camera.renders,
        perception_errors=[] if task.perception.errors is None else [
            InjectedErrorReport(iteration=e.iteration, box_dxy_m=e.box_dxy_m, box_dyaw_rad=e.box_dyaw_rad,
                                marker_dxy_m=e.marker_dxy_m, flipped_cells=e.flipped_cells)
            for e in task.perception.errors.drawn],
        config=config, provenance=provenance(config.model_dump(mode="json"), max_sim_s=task.max_sim_s))


def item_ledger(task, placements: list[PlacementResult]) -> ItemLedger:
    """The report's ``items``: the cell's ledger watch's account (the test suite checks every one it builds)."""
    return ledger_mod.account(task.ledger, placements)


def report_json_schema() -> dict:
    """The JSON schema of :class:`RunReport` (``tools/write_report_schema.py`` writes it to docs/)."""
    return RunReport.model_json_schema()


__all__ = ["ON_FLOOR_TOLERANCE_M", "BoundReport", "PlacementJudge", "PlacementResult", "RunReport",
           "TorqueDemandReport", "body_kinds_of", "build_report", "capacity", "items_in_box", "report_json_schema",
           "stream_bounds", "stream_items_in_box", "wall_time_split"]
