"""Shared fixtures. Everything here runs in sim time; no test measures wall-clock speed."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

#: The checkout these tests belong to. ``pyproject.toml`` puts it first on ``sys.path`` (``pythonpath``), so
#: that ``pytest`` and ``python -m pytest`` both test this checkout's ``cobot_fill``, never an installed copy;
#: PYTHONPATH carries it to what the tests start (the CLI in a subprocess, Ray's workers).
ROOT = Path(__file__).resolve().parents[1]
os.environ["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
os.environ.setdefault("MUJOCO_GL", "egl")

import cobot_fill  # noqa: E402

if Path(cobot_fill.__file__).resolve().parent != ROOT / "cobot_fill":
    raise pytest.UsageError(f"the tests import cobot_fill from {Path(cobot_fill.__file__).parent}, not from the "
                            f"checkout {ROOT}: run them from the checkout (pyproject.toml's pythonpath)")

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


def tool_path(name: str) -> Path:
    """``tools/<name>.py`` of the checkout (the test fails, never skips, when it is not there)."""
    tool = ROOT / "tools" / f"{name}.py"
    if not tool.is_file():
        pytest.fail(f"{tool} does not exist: the tools' tests need the checkout's tools/")
    return tool


def load_tool(name: str):
    """The module of ``tools/<name>.py`` (fails the test when it cannot be loaded)."""
    import importlib.util

    tool = tool_path(name)
    spec = importlib.util.spec_from_file_location(name, tool)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def random_occupancy(seed: int, shape: tuple[int, int], fill: float) -> np.ndarray:
    """An occupancy grid of ``shape`` for Alg. 1's property tests: about ``fill`` of its cells drawn from
    a mix of beliefs around the 0.2 free threshold (0.1999, 0.2, occupied, unknown), the rest free."""
    rng = np.random.default_rng(seed)
    values = rng.choice([0.0, 0.05, 0.1999, 0.2, 0.5, 0.95, 1.0], size=shape, p=[0.4, 0.1, 0.05, 0.05, 0.1, 0.1, 0.2])
    blank = rng.random(shape) > fill
    values[blank] = rng.choice([0.0, 0.1], size=int(blank.sum()))
    return values


#: The wait for the next item in the tests' runs [s] (``task.item_wait_s``; the scenarios' 20 s, at a run's
#: end, waits for an item the feeder no longer has): the belt brings the next one to the station within 6 s of
#: the last leaving it.
ITEM_WAIT_S = 8.0

#: Modules whose runs take longest (a whole scenario in a module fixture, a Ray sweep), started first so that
#: the parallel suite does not end waiting on one of them (``--dist loadgroup`` in pyproject.toml keeps each
#: module's tests on one worker, so its fixture runs once, but for :data:`SPREAD`'s; ``--no-loadscope-reorder``
#: keeps this order, where xdist would start the groups with the most tests first and these scenarios last).
SLOW_FIRST = ("test_scenarios.py", "test_collaboration.py", "test_fault_runs.py", "test_sweep.py",
              "test_exp_stiffness_modes.py", "test_mixed.py", "test_report.py", "test_perception.py",
              "test_layer_run.py", "test_numba_cache.py", "test_replay.py")
#: Modules whose tests share no fixture that runs the cell: each of their tests may go to any worker (the
#: fault runs' seven tests, two runs each, would otherwise hold one worker for two minutes).
SPREAD = ("test_fault_runs.py",)


@pytest.fixture(autouse=True)
def _close_worlds():
    """Every world a test built is closed after it: its renderers are freed on their render thread, not by
    the collector at some later point (where mujoco's Renderer.__del__ fails off its GL thread)."""
    yield
    from cobot_fill.sim.world import World

    World.close_all()


def pytest_addoption(parser):
    parser.addoption("--layer-conditions", default="suite",
                     help="tests/test_layer_run.py's conditions: suite (three), all, or names separated by commas")


def pytest_collection_modifyitems(session, config, items):
    def rank(item):
        name = item.path.name
        return SLOW_FIRST.index(name) if name in SLOW_FIRST else len(SLOW_FIRST)

    items.sort(key=rank)  # stable: the order within a module is kept
    for item in items:  # a module is one group (one worker), as --dist loadscope would keep it
        if item.path.name not in SPREAD:
            item.add_marker(pytest.mark.xdist_group(item.path.name))


#: Every item ledger (``task/ledger.py``) a report built in this process since the last check: the suite's
#: account of every item in every scenario it runs (:func:`_every_item_accounted_for`).
_LEDGERS: list = []


@pytest.fixture(scope="session", autouse=True)
def _watch_ledgers():
    """Wrap the report's one call that builds its ``items`` ledger, for the whole session, so that every report
    any test or fixture builds (a module's scenario fixture included) has its ledger kept for the check."""
    from cobot_fill.task import ledger

    account = ledger.account

    def keep(watch, placements):
        result = account(watch, placements)
        _LEDGERS.append((watch.config.name, watch.config.seed, result))
        return result

    ledger.account = keep
    yield
    ledger.account = account


@pytest.fixture(autouse=True)
def _every_item_accounted_for(request):
    """After each test: every run whose report was built since the last test (by the test or by a fixture it
    set up) accounts for every item. A test that means to lose one marks itself ``ledger_may_lose``."""
    yield
    built, _LEDGERS[:] = list(_LEDGERS), []
    if request.node.get_closest_marker("ledger_may_lose") is not None:
        return
    lost = [(name, seed, a.item, a.unaccounted_why) for name, seed, ledger in built for a in ledger.items
            if not a.accounted]
    if lost:
        pytest.fail(f"items unaccounted for (task/ledger.py): {lost}")
