"""The robot's sections: the simulated Panda at reset (``[robot]``) and the use of its Franka Hand
(``[gripper]``). Limits are Franka's (:mod:`cobot_fill.franka`)."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, model_validator

from cobot_fill import franka
from cobot_fill.config.base import Finite, Positive, StrictModel


class RobotConfig(StrictModel):
    """The simulated Panda."""

    initial_q_rad: tuple[Finite, Finite, Finite, Finite, Finite, Finite, Finite] = tuple(
        float(v) for v in franka.Q_READY
    )  # type: ignore[assignment]
    """Joint configuration at reset [rad]; also the null-space target."""
    initial_finger_width_m: Annotated[float, Field(ge=0, le=franka.HAND_MAX_WIDTH, allow_inf_nan=False)] = 0.08

    @model_validator(mode="after")
    def _within_joint_limits(self) -> RobotConfig:
        for i, (q, lo, hi) in enumerate(zip(self.initial_q_rad, franka.Q_MIN, franka.Q_MAX, strict=True)):
            if not lo <= q <= hi:
                raise ValueError(f"initial_q_rad[{i}] = {q} is outside the joint range [{lo}, {hi}]")
        return self


class GripperConfig(StrictModel):
    """Franka Hand use."""

    grasp_force_n: Annotated[float, Field(gt=0, le=franka.HAND_MAX_FORCE, allow_inf_nan=False)] = 30.0
    """Squeeze force per finger [N]."""
    speed_m_per_s: Annotated[float, Field(gt=0, le=0.2, allow_inf_nan=False)] = 0.1
    epsilon_m: Annotated[float, Field(gt=0, le=0.04, allow_inf_nan=False)] = 0.008
    """Grasp tolerance on the width, both ways [m]."""
    timeout_s: Positive = 2.0
    grasp_depth_m: Positive = 0.018
    """The fingertips close this far below the top of an item [m]: items are held by their top, so the
    fingers stay above the box walls and clear of neighbouring items (the hand's finger axis runs along
    the box diagonal) while the item slides."""
    release_opening_m: Annotated[float, Field(gt=0, le=0.04, allow_inf_nan=False)] = 0.01
    """Open this much wider than the item to let go of it [m]: half of it per finger. The pads stand in
    the gaps between the neighbours; opening further pushes them."""


__all__ = ["GripperConfig", "RobotConfig"]
