"""No stale compiled code (``cobot_fill/jit.py``): a change to a compiled function reaches every caller.

numba's ``cache=True`` keys a function's cache by its own file, and a compiled callee is compiled into its
caller: ``franka.limit_torque`` was once changed to take its ratio from the clamped torque, and
``tests/test_limits.py`` stayed green on the old code, cached with its caller ``TorqueDemand``'s
``_account`` in ``control/__pycache__``, until that folder was deleted. These tests redo that edit in a copy
of the package, in fresh interpreters: through :func:`cobot_fill.jit.njit` the caller sees it; with plain
``numba.njit(cache=True)`` it does not (the check can fail). They also check that everything compiled goes
through that decorator.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import json
import os
import pkgutil
import shutil
import subprocess
import sys
import types
from pathlib import Path

import pytest
from numba.core.dispatcher import Dispatcher

import cobot_fill
from cobot_fill import jit

PACKAGE = Path(cobot_fill.__file__).resolve().parent

#: numba's decorators that compile (and could cache) on their own.
NUMBA_DECORATORS = {"njit", "jit", "vectorize", "guvectorize", "cfunc", "generated_jit", "jit_module"}

#: The edit of the story: limit_torque's magnitude ratio from the command (clamped), not from the law's torque.
RATIO_OF_THE_LAW = "ratios[j] = abs(tau) / tau_max[j]"
RATIO_OF_THE_CLAMPED = "ratios[j] = min(abs(tau), tau_max[j]) / tau_max[j]"

#: Run in a fresh interpreter on the copy: one tick at 1.5 x the torque limits through TorqueDemand, whose
#: compiled _account calls franka.limit_torque (another module). Prints the peak ratio and the cache's record.
SCRIPT = """
import json, warnings
from pathlib import Path
warnings.simplefilter("always")
import cobot_fill
assert Path(cobot_fill.__file__).resolve().parent == Path.cwd() / "cobot_fill", cobot_fill.__file__
from cobot_fill import franka
from cobot_fill.control import torque_demand
demand = torque_demand.TorqueDemand(franka.TAU_MAX, 1.0)
demand.observe(1.5 * franka.TAU_MAX, 1.5 * franka.TAU_MAX)
stats = torque_demand._account.stats
print(json.dumps({"peak_ratio": float(demand.peak_ratio.max()), "hits": sum(stats.cache_hits.values()),
                  "misses": sum(stats.cache_misses.values())}))
"""

#: ``cobot_fill/jit.py`` as numba alone would have it: each function's cache keyed by its own file.
PLAIN_NUMBA_JIT = "import numba\n\nnjit = numba.njit(cache=True, nogil=True)\n"


def _package_modules() -> list[types.ModuleType]:
    """Every module of the package, imported."""
    names = ["cobot_fill", *(m.name for m in pkgutil.walk_packages([str(PACKAGE)], "cobot_fill."))]
    return [importlib.import_module(name) for name in names if not name.endswith("__main__")]


def _dispatchers() -> list[Dispatcher]:
    """The package's compiled functions (numba dispatchers among the modules' globals), each once."""
    found: dict[int, Dispatcher] = {}
    for module in _package_modules():
        for value in vars(module).values():
            if isinstance(value, Dispatcher) and value.py_func.__module__.startswith("cobot_fill"):
                found[id(value)] = value
    return list(found.values())


def _copy_package(root: Path, jit_source: str | None = None) -> Path:
    """``cobot_fill/`` (without its caches) and ``models/`` (:mod:`cobot_fill.paths`) into ``root``."""
    shutil.copytree(PACKAGE, root / "cobot_fill", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(PACKAGE.parent / "models", root / "models")
    if jit_source is not None:
        (root / "cobot_fill" / "jit.py").write_text(jit_source)
    (root / "probe.py").write_text(SCRIPT)
    return root


def _edit_limit_torque(root: Path) -> None:
    franka = root / "cobot_fill" / "franka.py"
    source = franka.read_text()
    assert source.count(RATIO_OF_THE_LAW) == 1
    franka.write_text(source.replace(RATIO_OF_THE_LAW, RATIO_OF_THE_CLAMPED))


def _probe(root: Path, **env: str) -> tuple[dict, str]:
    """Run the probe in a fresh interpreter on the copy in ``root``: its result and its stderr."""
    environment = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    environment.update({"PYTHONPATH": str(root), "XDG_CACHE_HOME": str(root / "user-cache"), **env})
    done = subprocess.run([sys.executable, "probe.py"], cwd=root, env=environment, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1]), done.stderr


def _caller_sees_the_edit(root: Path) -> bool:
    """Cache the caller, edit limit_torque, run again: did the caller compute with the edited callee?"""
    before, _ = _probe(root)
    assert before["peak_ratio"] == pytest.approx(1.5) and before["misses"] == 1  # compiled, then cached
    assert any((root / "cobot_fill" / "control" / "__pycache__").glob("torque_demand._account-*.nbi"))
    _edit_limit_torque(root)
    after, _ = _probe(root)
    return after["peak_ratio"] == pytest.approx(1.0)  # the clamped torque's ratio: the edit


def test_no_module_compiles_around_the_decorator():
    """Static: no module but ``cobot_fill/jit.py`` uses numba's decorators or passes ``cache=`` itself."""
    checked = 0
    for path in PACKAGE.rglob("*.py"):
        if path == PACKAGE / "jit.py":
            continue
        tree = ast.parse(path.read_text(), str(path))
        numba_names = {alias.asname or alias.name for node in ast.walk(tree) if isinstance(node, ast.Import)
                       for alias in node.names if alias.name.split(".")[0] == "numba"}
        for node in ast.walk(tree):
            where = f"{path.relative_to(PACKAGE.parent)}:{getattr(node, 'lineno', '?')}"
            if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "numba":
                assert not {a.name for a in node.names} & NUMBA_DECORATORS, f"{where}: use cobot_fill.jit.njit"
            if (isinstance(node, ast.Attribute) and node.attr in NUMBA_DECORATORS and isinstance(node.value, ast.Name)
                    and node.value.id in numba_names):
                raise AssertionError(f"{where}: numba.{node.attr}, not cobot_fill.jit.njit")
            if isinstance(node, ast.Call):
                assert not any(k.arg == "cache" for k in node.keywords if isinstance(node.func, ast.Attribute)
                               and node.func.attr in NUMBA_DECORATORS), f"{where}: cache= outside cobot_fill/jit.py"
        checked += 1
    assert checked > 50


def test_every_compiled_function_is_cached_by_the_sources():
    """At run time: every dispatcher of the package has the sources-keyed cache, and the files that hold them
    are exactly those hashed into the stamp (with ``jit.py``)."""
    dispatchers = _dispatchers()
    assert len(dispatchers) >= 15  # control/kernels.py alone has 8
    for dispatcher in dispatchers:
        assert isinstance(dispatcher._cache, jit._SourcesKeyedCache), dispatcher.py_func.__qualname__
        assert dispatcher._cache._cache_file._source_stamp == jit.sources_stamp()
    holding = {Path(d.py_func.__code__.co_filename).resolve() for d in dispatchers}
    assert set(jit.kernel_sources()) == holding | {PACKAGE / "jit.py"}
    assert PACKAGE / "franka.py" in holding and PACKAGE / "control" / "torque_demand.py" in holding


def _loaded_names(code: types.CodeType) -> set[str]:
    """The global (and attribute) names a function's code reads, its nested functions' included."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _loaded_names(const)
    return names


def _package_origins(path: Path) -> dict[str, set[str]]:
    """Per module-level name of ``path``: the package modules its value comes from (imports, and the imports
    its assignment reads)."""
    tree = ast.parse(path.read_text(), str(path))
    origins: dict[str, set[str]] = {}
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("cobot_fill"):
            for alias in node.names:
                submodule = f"{node.module}.{alias.name}"
                origins[alias.asname or alias.name] = {submodule if _is_module(submodule) else node.module}
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("cobot_fill"):
                    origins[alias.asname or alias.name.split(".")[0]] = {alias.name}
    for node in tree.body:
        if isinstance(node, ast.Assign | ast.AnnAssign) and node.value is not None:
            read = {n.id for n in ast.walk(node.value) if isinstance(n, ast.Name)}
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for target in targets:
                for name in (n.id for n in ast.walk(target) if isinstance(n, ast.Name)):
                    origins[name] = set().union(*(origins.get(r, set()) for r in read))
    return origins


def _is_module(name: str) -> bool:
    """Whether ``name`` (dotted) is an importable module, as opposed to a name inside one."""
    try:
        return importlib.util.find_spec(name) is not None
    except ModuleNotFoundError:
        return False


def test_what_a_kernel_reads_is_in_the_stamp():
    """numba freezes the module-level values a kernel reads into its code: those of the package come from
    files hashed into the stamp (the rule in ``cobot_fill/jit.py``), else an edit of them would go unseen."""
    stamped = set(jit.kernel_sources())
    checked = 0
    for dispatcher in _dispatchers():
        path = Path(dispatcher.py_func.__code__.co_filename).resolve()
        origins = _package_origins(path)
        for name in _loaded_names(dispatcher.py_func.__code__):
            for module in origins.get(name, ()):
                source = Path(importlib.util.find_spec(module).origin).resolve()
                assert source in stamped, (f"{dispatcher.py_func.__qualname__} ({path.name}) reads {name} from "
                                           f"{module}, which holds no kernel: pass it as an argument")
                checked += 1
    assert checked >= 2  # _account's limit_torque and perform's quintic_time_scaling


def test_an_edited_callee_reaches_its_cached_caller_in_another_module(tmp_path):
    """limit_torque edited in a copy of the package: the next interpreter's ``_account`` (torque_demand.py,
    unchanged) computes with the edit; the run after that loads it from the cache. Touching a kernel file
    (its mtime only) or editing a file without kernels keeps the cache."""
    root = _copy_package(tmp_path)
    assert _caller_sees_the_edit(root)
    warm, _ = _probe(root)
    assert warm == {"peak_ratio": pytest.approx(1.0), "hits": 1, "misses": 0}
    os.utime(root / "cobot_fill" / "control" / "torque_demand.py")
    with (root / "cobot_fill" / "paths.py").open("a") as paths:
        paths.write("# an edit where nothing is compiled\n")
    unchanged, _ = _probe(root)
    assert unchanged == warm


def test_plain_numba_cache_keeps_the_stale_callee(tmp_path):
    """The same with ``cobot_fill/jit.py`` as plain ``numba.njit(cache=True)``: the caller's cache, keyed by
    torque_demand.py alone, still runs the old limit_torque — what the issue saw, and what the check above
    catches."""
    root = _copy_package(tmp_path, PLAIN_NUMBA_JIT)
    assert not _caller_sees_the_edit(root)


def test_no_writable_cache_folder_compiles_with_a_warning(tmp_path):
    """Where the package's folder cannot take a ``__pycache__`` (as in a read-only site-packages), the user's
    cache folder holds the kernels; where that cannot be written either, they compile in each process, with
    a warning and the right result. (Blocked by files named like the folders: this runs as root too.)"""
    root = _copy_package(tmp_path)
    for folder in [root / "cobot_fill", *(p.parent for p in (root / "cobot_fill").rglob("__init__.py"))]:
        (folder / "__pycache__").write_text("")
    first, _ = _probe(root, PYTHONDONTWRITEBYTECODE="1")
    second, _ = _probe(root, PYTHONDONTWRITEBYTECODE="1")
    assert first["misses"] == 1 and second == {"peak_ratio": pytest.approx(1.5), "hits": 1, "misses": 0}
    assert any((root / "user-cache" / "numba").rglob("torque_demand._account-*.nbi"))
    (root / "blocked").write_text("")
    nowhere, stderr = _probe(root, PYTHONDONTWRITEBYTECODE="1", XDG_CACHE_HOME=str(root / "blocked"))
    assert nowhere["peak_ratio"] == pytest.approx(1.5) and nowhere["hits"] == 0
    assert "compiled in each process" in stderr
