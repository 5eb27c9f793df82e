"""Layer rule (docs/architecture.md): control, planning, strategy and perception never import mujoco."""

from __future__ import annotations

import ast
from pathlib import Path

import cobot_fill

PACKAGE = Path(cobot_fill.__file__).parent
PURE_LAYERS = ("control", "planning", "strategy", "perception")
SIM_ONLY = {"mujoco"}


def imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
            if node.module.startswith("cobot_fill."):
                names.add(node.module)
    return names


def test_pure_layers_do_not_import_the_simulator():
    checked = 0
    for layer in PURE_LAYERS:
        for path in (PACKAGE / layer).rglob("*.py") if (PACKAGE / layer).exists() else []:
            modules = imported_modules(path)
            assert not modules & SIM_ONLY, f"{path} imports mujoco"
            assert not any(m.startswith("cobot_fill.sim") or m.startswith("cobot_fill.task") for m in modules), (
                f"{path} imports a higher or simulator layer")
            checked += 1
    assert checked >= 5


def test_sim_does_not_import_the_controller():
    for path in (PACKAGE / "sim").rglob("*.py"):
        modules = imported_modules(path)
        assert not any(m.startswith("cobot_fill.control") for m in modules), f"{path} imports the controller"


def test_viz_imports_none_of_the_layers():
    """viz (rerun) is used by all and imports none of them (nor mujoco)."""
    paths = list((PACKAGE / "viz").rglob("*.py"))
    assert paths
    for path in paths:
        modules = imported_modules(path)
        assert not modules & SIM_ONLY, f"{path} imports mujoco"
        assert not any(m.startswith(f"cobot_fill.{layer}") for m in modules
                       for layer in ("control", "planning", "strategy", "perception", "sim", "task")), path
