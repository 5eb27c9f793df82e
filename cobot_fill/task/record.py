"""What a box-filling run did, as the FSM records it (the report adds ground truth)."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from cobot_fill.strategy import Placement
from cobot_fill.task.events import ReflexEvent


@dataclass
class Iteration:
    """One pick-and-place cycle."""

    start_s: float
    end_s: float = 0.0
    """When the arm had left the placed item [s] (0 until then)."""
    placement: Placement | None = None
    ok: bool = False
    """The place primitive ended in contact (ground truth judges the rest: the report's placements)."""
    release_xy: tuple[float, float] | None = None
    """Where the item was released, in B [m] (the TCP at release)."""


@dataclass
class TaskRecord:
    """What the run did, for the report."""

    placed: int = 0
    passed_on: int = 0
    """Items let go on the belt for it to carry on (``additions.pass_unfit_items``)."""
    failures: Counter = field(default_factory=Counter)
    iterations: list[Iteration] = field(default_factory=list)
    state_time_s: Counter = field(default_factory=Counter)
    end_reason: str = ""
    transitions: list[tuple[float, str, str]] = field(default_factory=list)
    """(sim time, state entered or the state a reflex happened in, note)."""
    reflexes: list[ReflexEvent] = field(default_factory=list)
    reorganized_xy: list[tuple[float, float]] = field(default_factory=list)
    """Reorganize mode: where each moved item ended, in B [m] (Alg. 2's reorganized list)."""


__all__ = ["Iteration", "TaskRecord"]
