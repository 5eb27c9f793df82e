"""The item the task picks, as it knows it: measured on the belt (:mod:`cobot_fill.perception.belt_item`)
and named from the catalogue of kinds (``scene.items.item_kinds``), with what follows from it for the
grasp and the placement (pure; no simulator).

- A kind the measurement matches gives its nominal sizes; an item that matches none is handled with its
  measured sizes.
- Grasp: a cylinder across its diameter, a carton across its width; the fingertips close
  :func:`~cobot_fill.config.models.grasp_depth_m` below its top.
- Footprint for Alg. 1: a cylinder's disc; a carton's rectangle grown on every side by half a grid
  cell, and across its width by its finger plate (:data:`FINGER_PLATE_M`) where that is more.
  - A cell reads free while less than half of it is covered: a neighbour's edge or corner may stand up
    to half a cell into a free subgrid. A disc slides off such an edge; a carton's corner catches on it
    and the carton stops short, or stands on it.
  - Held across its width, the carton has a plate standing out of the middle of each long side: one that
    meets a neighbour keeps the carton that far off it, and one over a neighbour's edge stops the slide
    (against a wall the plates pass over the wall's top, which is below the fingertips).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from cobot_fill.config.models import ItemKind, ScenarioConfig, grasp_depth_m
from cobot_fill.perception.belt_item import BeltItem
from cobot_fill.strategy import Footprint

#: Thickness of a finger plate of our hand (``models/panda/panda.xml``: 5 mm x 20 mm x 55 mm) [m].
FINGER_PLATE_M = 0.005
#: Half the width of a finger plate (20 mm, centred on the grasp) [m].
FINGER_HALF_WIDTH_M = 0.010


@dataclass(frozen=True)
class HeldItem:
    """An item's shape and sizes [m] (length along its x, width along its y: the grasp's width), its
    catalogue kind (an index into ``scene.items.item_kinds``; None: measured sizes), and, once measured
    on the belt, its centre in R [m] and the yaw of its length about R's z [rad]."""

    shape: Literal["cylinder", "carton"]
    length_m: float
    width_m: float
    height_m: float
    kind: int | None = None
    center_in_robot: NDArray[np.float64] | None = None
    yaw_rad: float = 0.0
    held_depth_m: float | None = None
    """How far below its top the fingertips hold it, when not its kind's (:meth:`grasp_depth_m`) [m]."""
    rolls: bool = False
    """A cylinder on its side (picked up again where it fell): a carton of its outline (its diameter by its
    length, held by its flat ends), planned with its finger plates and no margin, and never pushed after the
    release (it would roll)."""

    @classmethod
    def lying_cylinder(cls, kind: ItemKind, item: BeltItem, depth_m: float | None = None) -> HeldItem:
        """The cylinder of ``kind`` found lying (``item``: its width along its axis, the fingers closing on its
        flat ends; with ``depth_m``, the fingertips that far below its top, the item turned a quarter turn
        by :func:`~cobot_fill.perception.dropped_item.turned_across`, its width its diameter, held across its
        round side): as :attr:`rolls` says."""
        center = item.top_center_in_robot.copy()
        center[2] -= kind.diameter_m / 2
        length, width = (kind.diameter_m, kind.height) if depth_m is None else (kind.height, kind.diameter_m)
        return cls("carton", length, width, kind.diameter_m, None, center, item.yaw_rad, held_depth_m=depth_m,
                   rolls=True)

    @classmethod
    def of_kind(cls, kind: ItemKind, index: int) -> HeldItem:
        return cls(kind.shape, kind.length_m, kind.width_m, kind.height, index)

    @classmethod
    def measured(cls, item: BeltItem, kind: ItemKind | None, index: int | None) -> HeldItem:
        """The item measured on the belt: the kind's sizes when it is one, else the measurement's."""
        center = item.top_center_in_robot.copy()
        if kind is not None:
            center[2] -= kind.height / 2
            return cls(kind.shape, kind.length_m, kind.width_m, kind.height, index, center, item.yaw_rad)
        center[2] -= item.height_m / 2
        shape = "cylinder" if item.shape == "circle" else "carton"
        return cls(shape, item.length_m, item.width_m, item.height_m, None, center, item.yaw_rad)

    @property
    def is_carton(self) -> bool:
        return self.shape == "carton"

    def footprint(self, resolution_m: float, *, margin_m: float | None = None, plates: bool = True) -> Footprint:
        """The footprint Alg. 1 plans with on a grid of ``resolution_m`` (the module docstring): a carton
        ``margin_m`` larger on every side (None: half a cell) and, with ``plates``, across its width by its
        finger plate where that is more (without: the plate's gap is closed after the release)."""
        if self.is_carton:
            margin = resolution_m / 2 if margin_m is None else margin_m
            margin = 0.0 if self.rolls else margin  # (its long sides round: they slide off an edge, as a disc does)
            across = max(margin, FINGER_PLATE_M) if plates or self.rolls else margin
            return Footprint.rectangle(self.length_m + 2 * margin, self.width_m + 2 * across)
        return Footprint.circle(self.length_m)

    def grasp_depth_m(self, config: ScenarioConfig) -> float:
        if self.held_depth_m is not None:
            return self.held_depth_m
        return grasp_depth_m(self.height_m, config.gripper.grasp_depth_m, config.fingertips_clear_m)

    def finger_axis(self, yaw_rad: float) -> NDArray[np.float64]:
        """The finger axis (unit 2-vector) that holds a carton whose length lies at ``yaw_rad``: across it."""
        return np.array([-math.sin(yaw_rad), math.cos(yaw_rad)])


def held_item_for(config: ScenarioConfig, item: BeltItem, kind: int | None) -> HeldItem:
    """:meth:`HeldItem.measured` with the catalogue's kind ``kind`` (None: not in the catalogue)."""
    kinds = config.scene.items.item_kinds
    return HeldItem.measured(item, None if kind is None else kinds[kind], kind)


__all__ = ["FINGER_HALF_WIDTH_M", "FINGER_PLATE_M", "HeldItem", "held_item_for"]
