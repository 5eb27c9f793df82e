"""Faults on purpose (``[faults]``, ``docs/faults.md``): what breaks in a real cell, injected by the simulator
(:mod:`cobot_fill.sim.faults`), each off by default and drawn from the scenario's seed, so that a run with
faults is as reproducible as one without.

Rates are chances per occasion: per frame a camera delivers, per carry, per grasp. Durations are in sim time.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from cobot_fill.config.base import NonNegative, StrictModel

Probability = Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]


class CameraFaultsConfig(StrictModel):
    """The top-down camera's faults (its frames at every resolution: the box, the belt, the presence monitor)."""

    dropped_frame_rate: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)] = 0.0
    """Chance that a frame is never delivered: the driver hands out the last frame it had again."""
    frozen_per_min: NonNegative = 0.0
    """How often the stream freezes (episodes per minute of sim time, at random): the last frame is repeated,
    its time stamp new, for ``frozen_s``."""
    frozen_s: Annotated[float, Field(ge=0, le=30, allow_inf_nan=False)] = 2.0
    hole_rate: Probability = 0.0
    """Chance that a frame has holes in its depth: ``holes_per_frame`` square patches of ``hole_size_px``
    pixels a side, read as NaN (a reflective or dark surface, a saturated sensor)."""
    holes_per_frame: Annotated[int, Field(ge=1, le=50)] = 3
    hole_size_px: Annotated[int, Field(ge=1, le=400)] = 40
    marker_occluded_per_min: NonNegative = 0.0
    """How often something covers the conveyor's ArUco marker in the RGB (episodes per minute, at random),
    for ``marker_occluded_s`` each."""
    marker_occluded_s: Annotated[float, Field(ge=0, le=30, allow_inf_nan=False)] = 3.0

    @property
    def enabled(self) -> bool:
        return (self.dropped_frame_rate > 0 or self.frozen_per_min > 0 or self.hole_rate > 0
                or self.marker_occluded_per_min > 0)


class GripperFaultsConfig(StrictModel):
    """The Franka Hand's faults."""

    slip_probability: Probability = 0.0
    """Chance per carry that the item slips out of the fingers on the way to the box (the grip gives way at a
    random moment of the carry; the item falls where it is)."""

    close_fail_probability: Probability = 0.0
    """Chance per grasp that the fingers do not close at all (the command lost): they stay as they were."""

    @property
    def enabled(self) -> bool:
        return self.slip_probability > 0 or self.close_fail_probability > 0


class BeltFaultsConfig(StrictModel):
    """The conveyor's faults."""

    on_side_probability: Probability = 0.0
    """Chance per item that it arrives lying on its side (a carton on a long side, a cylinder on its round
    side, its axis across the belt)."""
    touching_probability: Probability = 0.0
    """Chance per item that the next one arrives right behind it, touching it, as it reaches the station."""
    gap_per_min: NonNegative = 0.0
    """How often the belt brings nothing for ``gap_s`` (episodes a minute, at random): a stalled infeed."""
    gap_s: Annotated[float, Field(ge=0, le=300, allow_inf_nan=False)] = 10.0

    @property
    def enabled(self) -> bool:
        return self.on_side_probability > 0 or self.touching_probability > 0 or self.gap_per_min > 0


class BoxFaultsConfig(StrictModel):
    """Faults at the box."""

    knock_per_min: NonNegative = 0.0
    """How often an item in the box is knocked (episodes a minute, at random, while the arm is away from the
    box): a torque of ``knock_torque_nm`` about a level axis in a random direction for 0.15 s; it tips over
    where there is room, and leans on its neighbours where there is none."""
    knock_torque_nm: Annotated[float, Field(gt=0, le=2, allow_inf_nan=False)] = 0.15
    """The default tips the default cylinder (0.25 kg, 6 cm; m g r = 0.074 N m holds it upright) onto its side
    in an empty box, where it stays (0.12 N m does not tip it, 0.2 N m throws it out)."""

    @property
    def enabled(self) -> bool:
        return self.knock_per_min > 0


class FaultsConfig(StrictModel):
    """``[faults]``: every fault off by default (``docs/faults.md``)."""

    camera: CameraFaultsConfig = CameraFaultsConfig()
    gripper: GripperFaultsConfig = GripperFaultsConfig()
    belt: BeltFaultsConfig = BeltFaultsConfig()
    box: BoxFaultsConfig = BoxFaultsConfig()

    @property
    def enabled(self) -> bool:
        return self.camera.enabled or self.gripper.enabled or self.belt.enabled or self.box.enabled


__all__ = ["BeltFaultsConfig", "BoxFaultsConfig", "CameraFaultsConfig", "FaultsConfig", "GripperFaultsConfig"]
