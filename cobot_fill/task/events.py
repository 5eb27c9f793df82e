"""What the box-filling task tells its observers (the recording, the report's ground-truth judge), as
small frozen dataclasses. Observers are called as ``observer(task, event)`` and dispatch on the type.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cobot_fill.perception.box_detection import BoxDetection
from cobot_fill.perception.camera import RGBDFrame
from cobot_fill.strategy import Placement


@dataclass(frozen=True)
class ReflexEvent:
    """A collision reflex: when [s], in which motion, how far over the thresholds (>= 1), and how it ended
    (``resumed`` or ``gave up``) with the time it took to clear [s], the time its spring took to let go
    within the torque-rate limit [s] (:class:`~cobot_fill.control.release.SpringRelease`) and what letting
    go at once would have asked of the joints [N m]."""

    time_s: float
    motion: str
    level: float
    outcome: str = ""
    cleared_after_s: float = 0.0
    released_after_s: float = 0.0
    release_peak_nm: float = 0.0


@dataclass(frozen=True)
class PerceptionEvent:
    """A look at the box: the last fused frame, the box detection, whether the scene was static."""

    time_s: float
    frame: RGBDFrame
    box: BoxDetection
    static: bool


@dataclass(frozen=True)
class SlipEvent:
    """The robot saw the item it carried leave its fingers (the fingers closed past the item's width, or the
    observer lost the item's weight at the hand): when [s] and how it was seen."""

    time_s: float
    cause: str


@dataclass(frozen=True)
class PlanEvent:
    """A plan of the placing strategy: the grid it planned on (OG, or OG* when reorganizing), the fused
    occupancy grid OG itself, the placement (None: no free subgrid), and, when reorganizing, the item
    centres detected and those already reorganized (in B [m])."""

    time_s: float
    box: BoxDetection
    grid: NDArray[np.float64]
    occupancy: NDArray[np.float64]
    placement: Placement | None
    detected_xy: tuple[tuple[float, float], ...] = ()
    reorganized_xy: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class PlacedEvent:
    """An item was released in the box and the arm has left it: the placement it was planned with, the
    box pose it was planned in (T_B^R, perceived), where the TCP let go (in R; None if never seen open),
    and how the place primitive ended (``cause`` empty when the slide met its contact)."""

    time_s: float
    iteration: int
    placement: Placement
    box_in_robot: NDArray[np.float64]
    release_tcp: NDArray[np.float64] | None
    slide_ok: bool
    cause: str = ""
    jammed: bool = False
    """Peg-in-hole: the item stopped on something above the floor and was let go there."""
    expected_xy: tuple[float, float] | None = None
    """Where the plan expects the item's centre in B [m] (None: the goal subgrid's centre)."""
    bounded_axes: tuple[str, ...] = ()
    """Axes of the slide that stopped at its travel bound, not on a contact (``additions.slide_bound``)."""
    layer: int = 0
    """The layer it was placed on (0: the floor)."""
    layer_surface_m: float = 0.0
    """That layer's surface above the floor as the height map showed it [m]."""


__all__ = ["PerceptionEvent", "PlacedEvent", "PlanEvent", "ReflexEvent"]
