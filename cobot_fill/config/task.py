"""The task's sections: the box-filling FSM (``[task]``), the placing strategy (``[strategy]``, paper
Alg. 1, with its support rule for layers, ``[strategy.support]``) and our additions to the paper's
method (``[additions]``), on by default; ``scenes/paper.toml`` switches every one off."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from cobot_fill.config.base import NonNegative, Positive, StrictModel


class TaskConfig(StrictModel):
    """The box-filling task (the FSM of ``docs/fsm.md``)."""

    max_retries: Annotated[int, Field(ge=0, le=20)] = 3
    """Retries of a failed step (marker not found, box not found, grasp failed, contact never found)
    before the FSM gives up on it."""
    retry_wait_s: Positive = 0.5
    """Hold between retries [s]."""
    item_wait_s: Positive = 20.0
    """How long to wait for the conveyor to bring an item before the run ends [s]."""
    static_wait_s: Positive = 0.5
    """Hold before perceiving again when the scene was not static [s]."""
    static_timeout_s: Positive = 60.0
    """Give up waiting for a static scene after this long [s]."""
    box_full_wait_s: Positive = 2.0
    """Hold before looking again while the box is full [s]."""
    box_full_timeout_s: NonNegative = 0.0
    """Keep waiting for space this long before the run ends [s] (0: a full box ends the run)."""
    clearance_m: Positive = 0.03
    """Height of a held item's bottom above the other items' tops on the way to the start [m]."""
    start_clearance_m: NonNegative = 0.004
    """``additions.start_clearance``: put an item down this far off the occupied cells around the start
    subgrid [m]."""
    start_search_step_m: NonNegative = 0.0015
    """``additions.feel_for_floor``: when the item put down at the start stops on something (a
    neighbour's rim in a narrow lane or pocket), lift it a little and feel for the floor again this far
    off in 8 directions (along B's y and x first), then twice as far — at most ``start_search_tries``
    times — before giving the start up [m]."""
    start_search_tries: Annotated[int, Field(ge=0, le=16)] = 16
    placement_tolerance_m: Positive = 0.015
    """A placement succeeds when the item's settled centre (ground truth, once the arm has left) is
    within this of the goal subgrid's centre [m], the item upright and the slide ended in contact. One
    grid cell plus 5 mm: the goal is the first free subgrid of a perceived 1 cm grid, so a half-covered
    cell beside a wall or a neighbour moves it a cell away from where the slide (and the seat) then
    correctly bring the item into contact; 5 mm is the box's slack and the perception error."""
    placement_max_tilt_deg: Annotated[float, Field(gt=0, le=45, allow_inf_nan=False)] = 5.0
    """... and tilted by less than this from the box's vertical [deg] (``items_upright`` too)."""
    placement_max_yaw_deg: Annotated[float, Field(gt=0, le=45, allow_inf_nan=False)] = 3.0
    """... and a carton turned by at most this from its planned yaw in the box [deg]."""
    max_items: Annotated[int, Field(ge=0)] | None = None
    """Stop after placing this many items (None: until the box is full or no item comes)."""
    mode: Literal["fill", "reorganize"] = "fill"
    """``fill``: pick from the conveyor and fill the box (paper 3.5); ``reorganize``: pick the items lying
    in the box and compact them with Alg. 2 (paper Fig. 11)."""
    reorganize_match_m: Positive = 0.02
    """Alg. 2: a detected item within this of a reorganized pose is that item [m]."""
    max_layers: Annotated[int, Field(ge=1, le=4)] = 1
    """Fill the box in up to this many layers (``docs/strategy.md``, "Layers"); 1: the floor only, the
    paper's single layer."""


class SupportConfig(StrictModel):
    """The support rule of a layered box (``docs/strategy.md``, "Layers"): a goal or a start on a layer
    above the floor is admissible when at least ``min_share`` of the footprint stands on surfaces within
    ``tolerance_m`` of the layer's height and its centre lies ``com_margin_m`` inside the support polygon."""

    min_share: Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)] = 0.75
    tolerance_m: Annotated[float, Field(gt=0, le=0.02, allow_inf_nan=False)] = 0.008
    """Also: a cell higher than the layer by more than this stands above it (occupied there) [m]."""
    com_margin_m: Annotated[float, Field(ge=0, le=0.05, allow_inf_nan=False)] = 0.0


class StrategyConfig(StrictModel):
    """Items placing strategy (paper Alg. 1) as the task uses it."""

    rule: Literal["paper", "scored"] = "scored"
    """The online placing rule (``docs/strategy.md``, "Rules"): ``paper``, Alg. 1's first free subgrid in
    scan order (with ``goal_policy``); ``scored``, every free subgrid of both orientations scored by its
    contact with walls and items and the room it leaves unusable, on every surface of a layered box."""
    carton_margin_m: Annotated[float, Field(ge=0, le=0.02, allow_inf_nan=False)] | None = 0.001
    """How far beyond each side of a carton the footprint the planner plans it with reaches [m]; None: half
    a grid cell, as before the scored rule (``docs/strategy.md``, "Rules": a cell reads free while less than
    half of it is covered, and the subgrid of a carton 55 mm wide was 7 cells).
    Across its width the finger plate is added where that is more, unless ``additions.close_finger_gap``
    closes the plate's gap (on one layer: in a box filled in layers the plates stay in)."""
    goal_policy: Literal["scan", "contact"] = "scan"
    """With ``rule = "paper"``: ``scan``, the paper's first empty subgrid; ``contact``, the most enclosed
    empty subgrid."""
    start_offset_m: Positive | None = None
    """Start further than one subgrid from the goal, up to this distance, when space allows [m]."""
    push_back_cells: Annotated[int, Field(ge=1, le=3)] = 2
    """With ``additions.push_back``: how far a displaced neighbour may overlap a goal [cells]."""
    support: SupportConfig = SupportConfig()
    """Where an item may stand on the items below it (``task.max_layers`` > 1)."""
    method: Literal["place_and_slide", "peg_in_hole"] = "place_and_slide"
    """``place_and_slide``: the paper's method, put down at a free start and slide along u to the goal;
    ``peg_in_hole``: the baseline it argues against, lowered straight down at the goal (start = goal,
    kept ``task.start_clearance_m`` off the occupied sides when ``additions.start_clearance`` is on) with
    the same contact detection and released where it stopped, a jam (contact above the floor) included."""


class AdditionsConfig(StrictModel):
    """Our additions to the paper's method, one switch each (``docs/additions.md`` says what each fixes
    and ``tools/exp_ablation.py`` measures what it buys). All ``false`` is the paper's pipeline
    (``scenes/paper.toml``)."""

    clear_sweep: bool = True
    """Alg. 1: prefer starts whose slide to the goal crosses no occupied cell (the paper's ring weights can
    choose a diagonal start past a neighbour, which the slide then shoves)."""
    push_back: bool = True
    """Alg. 1 (scan order): a goal that a displaced neighbour overlaps by at most
    ``strategy.push_back_cells`` on its -y or -x side counts as free when there is room behind the
    neighbour; the straight slide from the opposite side pushes it back (a box moved with the robot's item
    in it shoves the item's neighbour 2 cm off its wall, and the slot beside it was lost)."""
    near_start: bool = True
    """Alg. 1: with no border grid free to start from, a start nearer than one subgrid, overlapping the
    goal, as far from it as the free cells allow, instead of a drop at the goal (in the last lane of a box
    a carton has centimetres, not a subgrid, of room beside its goal)."""
    close_gaps: bool = True
    """Alg. 1 plans on the grid with its one-cell gaps closed: a free cell between two occupied ones along
    a row or a column reads occupied (a cell half covered by an item's edge reads occupied and free by
    turns along it, and a goal is taken beside a row that seems blocked but is not; no footprint of two
    cells or more loses a place by it)."""
    start_clearance: bool = True
    """Put the item down ``task.start_clearance_m`` off the occupied cells and walls around the start (the
    start subgrid touches its neighbours exactly; millimetres of error land the item on a rim)."""
    feel_for_floor: bool = True
    """A start where the item stops above the floor is felt around (``task.start_search_*``) before it is
    given up (in a lane barely wider than the item, the item rests on a neighbour's rim)."""
    give_up_blocked_goals: bool = True
    """A goal whose start stays blocked after ``task.max_retries`` looks counts as occupied from then on,
    and the next goal is tried; the paper's FSM has no such branch (the run ends there)."""
    slide_axes_in_box_frame: bool = True
    """The slide's axes stop one by one in the box's frame, not in R's (in a box at any yaw, R's axes do
    not meet the walls square: an axis stops on the wrong wall)."""
    second_slide_pass: bool = True
    """After a diagonal slide, a second pass along u from rest (an axis stops for good on its first
    contact, even a neighbour's side it was passing; the second pass lets it reach its real contact)."""
    slide_bound: bool = True
    """The slide goes no further than ``planning.slide_overrun_m`` past where the box's height map expects
    the item's contact, axis by axis (a 0.25 kg item needs about 1 N to push, a tenth of the slide's
    threshold: a neighbour met at a slant or a round one is pushed on, not felt, and both items end
    centimetres off)."""
    seat: bool = True
    """After the slide, a short contact move across u towards the goal's blocked side (the start clearance
    and the grasp offset would otherwise stay in the box; a row drifts out of its subgrids)."""
    guarded_approach: bool = True
    """Contact-detection towards a surface perception expects (the conveyor's belt for the pick, the box's
    floor for the put-down) goes at ``planning.approach_speed_m_per_s`` until ``planning.approach_guard_m``
    above it, and only then at the contact speed (the paper's 3 cm/s all the way costs 5 s a pick), the
    contact test on all the way."""
    guarded_slide: bool = True
    """The slide goes at ``planning.slide_approach_speed_m_per_s`` until every axis of it is
    ``planning.slide_guard_m`` short of where the box's height map expects the item's contact, and only
    then at the contact speed (the paper slides at 3 cm/s all the way: 8 cm took 2.6 s), the contact test on
    all the way."""
    plan_during_pick: bool = True
    """Look at the box while the gripper closes on the conveyor's item (the arm is out of the camera's view
    of the box there) and plan the place then; carry the item straight to its start, and go from the place
    straight to the next pick, not by home (the paper's cycle returns home twice an iteration). It looks
    from the observe position as before when the arm at the pick would hide the box, or when the monitor
    stopped the arm or the human acted since the look."""
    close_finger_gap: bool = True
    """After letting go of a carton whose finger plate stood between it and a neighbour or a wall, the
    closed fingers push it across its width into that contact (``docs/strategy.md``, "Rules"); the planner
    then plans cartons without their plates (a plate kept each row 5 mm off the last). On one layer only:
    beside the stacks of a box filled in layers the hand's body has no room for it."""
    retarget_goals: bool = True
    """A plan whose slide the contact map says ends away from its goal, in a free subgrid of its own on one
    layer, takes that subgrid as its goal; a goal passed over as not reached leaves up to 8 tries, not 4,
    and the plan nearest its goal, not the first, is kept when none is reached (the grid places a
    neighbour's side only to half a cell: a carton planned beside one slid on 4 cm to its real contact). On
    one layer a goal whose put-down lands a cylinder on a neighbour is passed over for one with a clear start."""
    pass_unfit_items: bool = True
    """An item the box has no place for, while another kind of the catalogue still has one, is let go on the
    belt, which carries it on out of the cell, and the next is picked (``cobot_fill/task/passing.py``); the
    paper's cell ends the box at the first item that does not fit. The verdict is taken on a look at the box
    while the gripper closes (``plan_during_pick``'s; without that addition the look serves the verdict
    only); the report counts the items passed on (``items_passed_on``)."""
    pass_unpickable_items: bool = True
    """An item the robot fails to pick ``task.max_retries`` times over (fingers that do not close, two items
    touching that measure wider than the hand opens) is let go by on the belt and the next is picked
    (``failures``: ``item not picked, passed on``); the paper's cell gives the run up."""
    reorganize_others_as_obstacles: bool = True
    """Alg. 2: keep the items not yet reorganized in OG* (the paper removes every detected item, so a goal
    or start can lie on an item that is still there)."""

    def names(self) -> tuple[str, ...]:
        """The additions' names, in the order of the file."""
        return tuple(type(self).model_fields)


__all__ = ["AdditionsConfig", "StrategyConfig", "SupportConfig", "TaskConfig"]
