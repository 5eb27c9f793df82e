"""``additions.pass_unfit_items``: an item the box has no place for is let go on the belt, which carries
it on out of the cell (:meth:`cobot_fill.sim.conveyor.Conveyor.pass_on`), so that the items after it may
still fill the box; the paper's cell ends the box at the first item that does not fit.

The verdict is taken on the look at the box the task takes while the gripper closes on the belt
(``additions.plan_during_pick``): no place for this item, and a place for another kind of the catalogue
(else the box is full for every item, and the run ends as before: *Box full*). On one layer a place whose
put-down would land the item on a neighbour is no place: in a nearly full box such starts stopped on the
neighbours' rims, start after start. A lookahead of what the
belt brings next is not needed for it: the conveyor's catalogue says what may come (pure; no simulator).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from cobot_fill.config.models import ItemKind
from cobot_fill.task.clearances import lands_on_a_neighbour
from cobot_fill.task.held_item import HeldItem


def passes_on(plan_for: Callable[[HeldItem], object | None], held: HeldItem, kinds: Sequence[ItemKind]) -> bool:
    """Whether ``held`` should be let go on the belt: ``plan_for`` finds it no place, and finds one for
    another of ``kinds`` (the catalogue; a kind of the same sizes is the same item)."""
    if plan_for(held) is not None:
        return False
    sizes = (held.shape, held.length_m, held.width_m, held.height_m)
    others = [HeldItem.of_kind(kind, k) for k, kind in enumerate(kinds)]
    return any(plan_for(other) is not None for other in others
               if (other.shape, other.length_m, other.width_m, other.height_m) != sizes)


def clear_places(plan_with_map: Callable[[HeldItem], tuple[object | None, object]], box_in_robot: NDArray[np.float64],
                 *, one_layer: bool) -> Callable[[HeldItem], object | None]:
    """The verdict's planner from the task's (``plan_with_map(held)``: the plan or None, and the contact map):
    on one layer, None too where the plan found lands the item on a neighbour
    (:func:`~cobot_fill.task.clearances.lands_on_a_neighbour`: its goal had no clear start)."""
    def plan_for(held: HeldItem) -> object | None:
        plan, contact_map = plan_with_map(held)
        if plan is not None and one_layer and lands_on_a_neighbour(plan, held, contact_map, box_in_robot):
            return None
        return plan
    return plan_for


__all__ = ["clear_places", "passes_on"]
