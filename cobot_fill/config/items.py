"""The items the conveyor brings (``[scene.items]``): one kind, given by the single-kind keys, or several
(``[[scene.items.kinds]]``), each a cylinder or a carton the Franka Hand can grasp
(:func:`cobot_fill.grasp.hand_grasps`). Which kind comes when is the seeded stream of
:mod:`cobot_fill.config.item_stream`."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, model_validator

from cobot_fill import franka, grasp
from cobot_fill.config.base import Positive, StrictModel, Vec3Positive
from cobot_fill.config.item_stream import kind_stream


class ItemKind(StrictModel):
    """One kind of item the conveyor brings: a cylinder standing on its end (``diameter_m``, ``height_m``)
    or a carton lying on a face (``size_m`` = length, width, height, the length along the carton's x).
    The hand grasps a cylinder across its diameter and a carton across its width."""

    shape: Literal["cylinder", "carton"] = "cylinder"
    diameter_m: Positive | None = None
    height_m: Positive | None = None
    size_m: Vec3Positive | None = None
    mass_kg: Positive = 0.25
    friction: Positive = 0.4
    """Sliding friction (MuJoCo takes the larger of two geoms')."""
    weight: Positive = 1.0
    """Relative share of the stream (``order = "random"``)."""

    @model_validator(mode="after")
    def _sizes_match_the_shape(self) -> ItemKind:
        if self.shape == "cylinder":
            if self.diameter_m is None or self.height_m is None or self.size_m is not None:
                raise ValueError("a cylinder gives diameter_m and height_m (not size_m)")
        else:
            if self.size_m is None or self.diameter_m is not None or self.height_m is not None:
                raise ValueError("a carton gives size_m = [length, width, height] (not diameter_m or height_m)")
            if self.size_m[1] > self.size_m[0]:
                raise ValueError(f"size_m: the width {self.size_m[1]} exceeds the length {self.size_m[0]} "
                                 "(give [length, width, height])")
        if not grasp.hand_grasps(self.grasp_width_m):
            across = "diameter" if self.shape == "cylinder" else "width"
            raise ValueError(f"the {across} {self.grasp_width_m} m is wider than the Franka Hand grasps "
                             f"({grasp.GRASP_MAX_WIDTH_M} m across the grasp)")
        return self

    @property
    def length_m(self) -> float:
        """Extent along the item's x [m] (a cylinder's diameter)."""
        return self.diameter_m if self.size_m is None else self.size_m[0]

    @property
    def width_m(self) -> float:
        """Extent along the item's y [m], the width the hand grasps across."""
        return self.diameter_m if self.size_m is None else self.size_m[1]

    @property
    def height(self) -> float:
        """Height of the item as it stands [m]."""
        return self.height_m if self.size_m is None else self.size_m[2]

    @property
    def grasp_width_m(self) -> float:
        return self.width_m

    @property
    def area_m2(self) -> float:
        """Area of the floor the item covers [m^2]."""
        return math.pi * self.diameter_m ** 2 / 4 if self.shape == "cylinder" else self.length_m * self.width_m

    @property
    def label(self) -> str:
        if self.shape == "cylinder":
            return f"cylinder {self.diameter_m * 1000:.0f} x {self.height_m * 1000:.0f} mm"
        return "carton " + " x ".join(f"{v * 1000:.0f}" for v in self.size_m) + " mm"


class ItemsConfig(StrictModel):
    """The items the conveyor brings: ``count`` of them, of one kind (the single-kind keys below: a
    cylinder, "motor shells") or of several (``kinds``), in a seeded random or a cyclic ``order``."""

    count: Annotated[int, Field(ge=0, le=200)] = 12
    order: Literal["random", "cycle"] = "random"
    """``random``: each item's kind drawn with the kinds' ``weight`` from the scenario's seed; ``cycle``:
    the kinds in turn."""
    diameter_m: Annotated[float, Field(gt=0, lt=franka.HAND_MAX_WIDTH, allow_inf_nan=False)] = 0.06
    height_m: Positive = 0.06
    mass_kg: Positive = 0.25
    friction: Positive = 0.4
    """Sliding friction of the items (against each other; MuJoCo takes the larger of two geoms'):
    machined, slightly oily steel shells. With 0.6 a row of items buckles under the 10 N slide of the
    next one and the default box filled 17 of 20 instead of 19."""
    kinds: tuple[ItemKind, ...] = ()
    """The kinds of a mixed stream; empty: one cylinder of the single-kind keys above. Items standing in
    the box at the start and the human's supply are of the first kind."""

    @model_validator(mode="after")
    def _one_way_to_give_the_kinds(self) -> ItemsConfig:
        single = {"diameter_m", "height_m", "mass_kg", "friction"} & self.model_fields_set
        if self.kinds and single:
            raise ValueError(f"{', '.join(sorted(single))}: with kinds, each kind gives its own size, mass and "
                             "friction")
        return self

    @property
    def item_kinds(self) -> tuple[ItemKind, ...]:
        """The kinds of the stream (one cylinder of the single-kind keys when ``kinds`` is empty)."""
        if self.kinds:
            return self.kinds
        return (ItemKind(shape="cylinder", diameter_m=self.diameter_m, height_m=self.height_m,
                         mass_kg=self.mass_kg, friction=self.friction),)

    def stream(self, seed: int) -> tuple[int, ...]:
        """The kind (an index into :attr:`item_kinds`) of each of the ``count`` items, in the order the
        conveyor brings them; ``random`` draws from ``SeedSequence(seed, spawn_key=(4,))``
        (:func:`~cobot_fill.config.item_stream.kind_stream`)."""
        return kind_stream([kind.weight for kind in self.item_kinds], self.count, self.order, seed)

    @property
    def max_height_m(self) -> float:
        return max(kind.height for kind in self.item_kinds)

    @property
    def min_height_m(self) -> float:
        return min(kind.height for kind in self.item_kinds)


__all__ = ["ItemKind", "ItemsConfig"]
