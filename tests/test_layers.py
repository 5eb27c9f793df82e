"""The layers (``docs/architecture.md``), checked through every chain of imports, not only direct ones:

- control, planning, strategy and perception never reach mujoco, the simulator (``sim``) or the task;
- the simulator never reaches the controller (``control``) nor Pinocchio;
- the FSM's module (``task/box_filling.py``) never reaches the simulator, mujoco or the ground-truth judges
  (``task/report.py``'s placement judge, ``task/safety_judge.py``, the item ledger ``task/ledger.py``): it
  decides from perception, the robot's own state and its clock;
- viz (rerun) reaches none of the layers.

An import counts wherever it is written (inside a function too: it runs when the function does), and
importing ``a.b.c`` runs ``a`` and ``a.b`` (their ``__init__``) first.
"""

from __future__ import annotations

import ast
from collections import deque
from pathlib import Path

import pytest

import cobot_fill

PACKAGE = Path(cobot_fill.__file__).parent


def module_files(root: Path, package: str) -> dict[str, Path]:
    """Every module of the package under ``root``: dotted name -> file (a package is its ``__init__``)."""
    files = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        files[".".join([package, *parts])] = path
    return files


def _with_parents(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:k]) for k in range(1, len(parts) + 1)]


def import_graph(root: Path, package: str) -> dict[str, set[str]]:
    """module -> the modules it imports (the package's own by full name with their parent packages, others by
    their top-level name), every import statement in the file counted."""
    files = module_files(root, package)
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        is_package = path.name == "__init__.py"
        here = name if is_package else name.rpartition(".")[0]
        targets: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    targets.update(_with_parents(alias.name) if alias.name.startswith(package + ".")
                                   or alias.name == package else [alias.name.split(".")[0]])
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = here.split(".")[: len(here.split(".")) - (node.level - 1)]
                    module = ".".join(base + ([node.module] if node.module else []))
                else:
                    module = node.module or ""
                if module == package or module.startswith(package + "."):
                    targets.update(_with_parents(module))
                    for alias in node.names:  # ``from a.b import c`` with c a module imports it
                        if f"{module}.{alias.name}" in files:
                            targets.update(_with_parents(f"{module}.{alias.name}"))
                elif module:
                    targets.add(module.split(".")[0])
        targets.discard(name)
        graph[name] = targets
    return graph


def chain_to(graph: dict[str, set[str]], start: str, forbidden) -> list[str] | None:
    """The shortest chain of imports from ``start`` to a module ``forbidden(name)`` accepts, or None."""
    parents: dict[str, str | None] = {start: None}
    queue = deque([start])
    while queue:
        name = queue.popleft()
        if name != start and forbidden(name):
            chain = [name]
            while parents[chain[-1]] is not None:
                chain.append(parents[chain[-1]])
            return chain[::-1]
        for target in sorted(graph.get(name, ())):
            if target not in parents:
                parents[target] = name
                queue.append(target)
    return None


def _under(*prefixes: str):
    return lambda name: any(name == p or name.startswith(p + ".") for p in prefixes)


#: (modules the rule covers, what they must not reach, why)
RULES = [
    (_under(*(f"cobot_fill.{layer}" for layer in ("control", "planning", "strategy", "perception"))),
     _under("mujoco", "cobot_fill.sim", "cobot_fill.task"), "a pure layer reaches the simulator or the task"),
    (_under("cobot_fill.sim"), _under("cobot_fill.control", "pinocchio"), "the simulator reaches the controller"),
    (_under("cobot_fill.task.box_filling"),
     _under("cobot_fill.sim", "mujoco", "cobot_fill.task.report", "cobot_fill.task.placement_judge",
            "cobot_fill.task.safety_judge", "cobot_fill.task.ledger"),
     "the FSM reaches the simulator or a ground-truth judge"),
    (_under("cobot_fill.viz"), _under("mujoco", *(f"cobot_fill.{layer}" for layer in
                                                  ("control", "planning", "strategy", "perception", "sim", "task"))),
     "viz reaches a layer"),
]


def violations(graph: dict[str, set[str]]) -> list[str]:
    found = []
    for covered, forbidden, why in RULES:
        for module in sorted(graph):
            if covered(module):
                chain = chain_to(graph, module, forbidden)
                if chain is not None:
                    found.append(f"{why}: {' -> '.join(chain)}")
    return found


def test_the_layers_hold_through_every_chain_of_imports():
    graph = import_graph(PACKAGE, "cobot_fill")
    assert "cobot_fill.task.box_filling" in graph and "cobot_fill.sim.world" in graph
    assert sum(1 for name in graph if name.startswith("cobot_fill.control")) >= 5
    assert violations(graph) == []


@pytest.mark.parametrize("planted, rule", [
    ("strategy/ideal.py", "a pure layer reaches the simulator"),
    ("sim/conveyor.py", "the simulator reaches the controller"),
    ("task/box_filling.py", "the FSM reaches the simulator"),
])
def test_a_planted_import_two_steps_away_is_found(tmp_path, planted, rule):
    """The check of the check: a copy of the package where ``planted`` imports a new module that imports
    what the rule forbids (``mujoco``, the controller through planning's old route, the simulator); the
    chain is found and printed."""
    copy = tmp_path / "cobot_fill"
    for path in PACKAGE.rglob("*.py"):
        target = copy / path.relative_to(PACKAGE)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(path.read_text())
    via = {"a pure layer reaches the simulator": "import mujoco\n",
           "the simulator reaches the controller": "from cobot_fill.control import impedance\n",
           "the FSM reaches the simulator": "from cobot_fill.sim.world import World\n"}[rule]
    (copy / "relay.py").write_text(via)
    planted_import = "\n\ndef _planted():\n    from cobot_fill import relay\n"
    (copy / planted).write_text((copy / planted).read_text() + planted_import)
    found = violations(import_graph(copy, "cobot_fill"))
    module = "cobot_fill." + planted.removesuffix(".py").replace("/", ".")
    assert any(v.startswith(rule) and f"{module} -> cobot_fill.relay" in v for v in found), found


def test_chain_to_finds_the_shortest_chain():
    graph = {"a": {"b", "c"}, "b": {"d"}, "c": {"x"}, "d": {"x"}}
    assert chain_to(graph, "a", lambda n: n == "x") == ["a", "c", "x"]
    assert chain_to(graph, "b", lambda n: n == "c") is None
