"""The recording section (``[viz]``): what the rerun recording logs and how often."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from cobot_fill.config.base import Positive, StrictModel


class VizConfig(StrictModel):
    """The rerun recording (``cobot-fill run --rrd`` / ``--spawn``)."""

    decimation_ticks: Annotated[int, Field(ge=1, le=10000)] = 20
    """Log the time series every this many 1 ms ticks (20: 50 Hz)."""
    images: bool = True
    """Log the camera's RGB and depth at each perception request."""
    scene_3d_period_s: Positive = 0.2
    """Log the robot's and the items' 3D poses this often [s of sim time]."""


__all__ = ["VizConfig"]
