"""Shared fixtures. Everything here runs in sim time; no test measures wall-clock speed."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from cobot_fill import franka  # noqa: E402
from cobot_fill.config import ScenarioConfig, parse_scenario  # noqa: E402


@pytest.fixture
def config() -> ScenarioConfig:
    """The default scenario."""
    return parse_scenario({})


@pytest.fixture
def empty_cell_config() -> ScenarioConfig:
    """The default scenario without items (nothing on the belt)."""
    return parse_scenario({"scene": {"items": {"count": 0}}})


def random_arm_configurations(rng: np.random.Generator, n: int, margin: float = 0.0) -> np.ndarray:
    """n joint configurations drawn uniformly inside Franka's limits (shrunk by ``margin`` rad)."""
    return rng.uniform(franka.Q_MIN + margin, franka.Q_MAX - margin, size=(n, 7))
