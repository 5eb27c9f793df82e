"""The perception section (``[perception]``, paper 3.1): the occupancy grid from the top-down camera,
the marker's pose, and the errors injected into what perception reports (``[perception.error]``)."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from cobot_fill.config.base import NonNegative, Positive, StrictModel


class PerceptionErrorConfig(StrictModel):
    """Errors injected into what perception reports, to measure how the method copes with it (default:
    none; ``docs/perception.md``). Each is drawn once per iteration (a pick-and-place cycle) from a
    generator seeded by the scenario's seed, apart from the camera's noise, and holds for the whole
    iteration, as a wrong estimate would."""

    box_xy_std_m: NonNegative = 0.0
    """Standard deviation of the detected box pose's offset along each of R's x and y [m]."""
    box_yaw_std_rad: NonNegative = 0.0
    """Standard deviation of the detected box yaw's offset, about the box's centre [rad]."""
    grid_flip_fraction: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = 0.0
    """Share of the occupancy grid's cells whose belief the strategy sees flipped (p -> 1 - p)."""
    marker_xy_std_m: NonNegative = 0.0
    """Standard deviation of the pick pose's offset from the marker along each of R's x and y [m]."""

    @property
    def enabled(self) -> bool:
        return any(v > 0 for v in (self.box_xy_std_m, self.box_yaw_std_rad, self.grid_flip_fraction,
                                   self.marker_xy_std_m))


class PerceptionConfig(StrictModel):
    """Perception from the top-down camera (paper 3.1)."""

    grid_resolution_m: Positive = 0.01
    """Occupancy grid cell size [m] (the paper: 1 cm)."""
    grid_frames: Annotated[int, Field(ge=1, le=60)] = 5
    """Depth frames fused per grid request."""
    p_hit: Annotated[float, Field(gt=0.5, lt=1, allow_inf_nan=False)] = 0.75
    """Inverse sensor model: occupancy probability after one 'occupied' observation."""
    p_miss: Annotated[float, Field(gt=0, lt=0.5, allow_inf_nan=False)] = 0.25
    """... after one 'free' observation."""
    log_odds_max: Positive = 3.0
    """Clamp of the log-odds (|l| <= 3: p within [0.047, 0.953]), so a removed item reads free within
    4 frames."""
    marker_refine_with_depth: bool = True
    """Refine the ArUco pose with the depth over the marker (distance and normal)."""
    max_invalid_fraction: Annotated[float, Field(gt=0, lt=1, allow_inf_nan=False)] = 0.2
    """A frame with more of its depth pixels invalid (NaN, 0) than this is not used: the camera looks again
    (``perception/frame_check.py``; the noise model's missing pixels are 1 %)."""
    look_again_s: Annotated[float, Field(gt=0, le=120, allow_inf_nan=False)] = 10.0
    """How long the camera keeps looking again, a frame period at a time, for a frame fit to use (not stale,
    frozen or holed) or, from home, for the conveyor's marker [s] of sim time."""
    error: PerceptionErrorConfig = PerceptionErrorConfig()
    """Injected errors (default none): :class:`PerceptionErrorConfig`."""


__all__ = ["PerceptionConfig", "PerceptionErrorConfig"]
