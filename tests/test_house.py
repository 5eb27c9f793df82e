"""The house stays easy to walk (``docs/architecture.md``): no file in ``cobot_fill/`` over
:data:`MAX_FILE_LINES` lines, no function (or method) over :data:`MAX_FUNCTION_LINES` from its ``def`` to its
last line, docstring included; the failure lists every one over."""

from __future__ import annotations

import ast
from pathlib import Path

import cobot_fill

PACKAGE = Path(cobot_fill.__file__).parent
MAX_FILE_LINES = 450
MAX_FUNCTION_LINES = 80


def long_functions(source: str, limit: int = MAX_FUNCTION_LINES) -> list[tuple[str, int, int]]:
    """(qualified name, first line, length) of every function in ``source`` longer than ``limit`` lines."""
    found = []

    def visit(node, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    start = min([child.lineno, *(d.lineno for d in child.decorator_list)])
                    length = child.end_lineno - start + 1
                    if length > limit:
                        found.append((name, start, length))
                visit(child, name + ".")
            else:
                visit(child, prefix)

    visit(ast.parse(source), "")
    return found


def test_no_file_and_no_function_is_too_long():
    files = sorted(PACKAGE.rglob("*.py"))
    assert len(files) > 50
    too_long = []
    for path in files:
        text = path.read_text()
        lines = len(text.splitlines())
        name = path.relative_to(PACKAGE.parent)
        if lines > MAX_FILE_LINES:
            too_long.append(f"{name}: {lines} lines")
        too_long += [f"{name}:{line} {function}: {length} lines" for function, line, length in long_functions(text)]
    assert too_long == [], "\n".join(too_long)


def test_the_plan_place_entry_is_short():
    """The place plan is a few short functions on a context built once; its entry at most 40 lines."""
    from cobot_fill.task import place_plan

    source = Path(place_plan.__file__).read_text()
    assert [n for n, _, _ in long_functions(source, 40) if n == "plan_place"] == []
    assert "plan_place" in {n.name for n in ast.walk(ast.parse(source)) if isinstance(n, ast.FunctionDef)}


def test_the_check_sees_a_long_method_and_not_a_short_one():
    body = "\n".join(f"        x{k} = {k}" for k in range(85))
    source = f"class A:\n    @staticmethod\n    def long(self):\n{body}\n\n    def short(self):\n        return 1\n"
    assert long_functions(source) == [("A.long", 2, 87)]
    assert long_functions("def f():\n    return 1\n") == []
