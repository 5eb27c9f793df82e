"""The box-filling finite state machine (paper 3.5; the table is also in ``docs/fsm.md``), on the
``transitions`` library.

The paper's three states — Pick from conveyor, Move to start pose, Place — iterate while items arrive
and the grid has space; reorganizing (``task.mode = "reorganize"``, paper Fig. 11) replaces Pick from
conveyor with Pick from box (its own triggers: ``reorganized``, ``item_dropped``). A real cell adds
waiting for a static scene, holding while the box is full, and failure branches with bounded retries
and a recorded cause. :data:`TRANSITIONS` is the table (also in ``docs/fsm.md``; a test compares the
two). Each state's handler runs its motions to their acknowledgement events in sim time and fires the
trigger that leads on.
"""

from __future__ import annotations

STATES = (
    "pick_from_conveyor",
    "pick_from_box",
    "move_to_start_pose",
    "place",
    "wait_for_static_scene",
    "box_full",
    "done",
)

#: (trigger, source, destination)
TRANSITIONS = (
    ("picked", "pick_from_conveyor", "move_to_start_pose"),
    ("retry_pick", "pick_from_conveyor", "pick_from_conveyor"),
    ("passed_on", "pick_from_conveyor", "pick_from_conveyor"),
    ("no_more_items", "pick_from_conveyor", "done"),
    ("at_start", "move_to_start_pose", "place"),
    ("retry_start", "move_to_start_pose", "move_to_start_pose"),
    ("scene_not_static", "move_to_start_pose", "wait_for_static_scene"),
    ("scene_static", "wait_for_static_scene", "move_to_start_pose"),
    ("full", "move_to_start_pose", "box_full"),
    ("space", "box_full", "move_to_start_pose"),
    ("placed", "place", "pick_from_conveyor"),
    ("replan", "place", "move_to_start_pose"),
    ("item_lost", "move_to_start_pose", "pick_from_conveyor"),
    ("item_lost", "place", "pick_from_conveyor"),
    ("item_lost", "wait_for_static_scene", "pick_from_conveyor"),
    ("item_lost", "box_full", "pick_from_conveyor"),
    ("give_up", "pick_from_conveyor", "done"),
    ("give_up", "move_to_start_pose", "done"),
    ("give_up", "wait_for_static_scene", "done"),
    ("give_up", "box_full", "done"),
    ("picked", "pick_from_box", "move_to_start_pose"),
    ("retry_pick", "pick_from_box", "pick_from_box"),
    ("no_more_items", "pick_from_box", "done"),
    ("reorganized", "place", "pick_from_box"),
    ("item_dropped", "move_to_start_pose", "pick_from_box"),
    ("item_dropped", "place", "pick_from_box"),
    ("item_dropped", "wait_for_static_scene", "pick_from_box"),
    ("item_dropped", "box_full", "pick_from_box"),
    ("give_up", "pick_from_box", "done"),
)
