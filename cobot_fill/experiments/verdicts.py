"""The tools' verdicts (``tools/bench_*.py``, ``tools/eval_perception.py``, ``tools/exp_*.py``) and their exit code.

A tool's checks are a fixed list, ``name -> verdict``, with every check in it whatever the run measured:
``True`` PASS, ``False`` FAIL (measured, and the target missed), ``None`` NOT MEASURED (a run it needs
failed or was not made, e.g. left out by the tool's selection flags, or its figure is missing or NaN). The
exit code is 0 only when every check is PASS: a miss or a check that could not be measured gives 1.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Iterable, Mapping
from typing import IO, TypeVar

T = TypeVar("T")

#: A check's verdict: True PASS, False FAIL, None NOT MEASURED.
Verdict = bool | None


def verdict_of(value: object) -> Verdict:
    """A check's result as a verdict: None stays None (NOT MEASURED), anything else is its truth
    (``numpy.bool_`` included, which ``is True`` would not see)."""
    return None if value is None else bool(value)


def label(verdict: Verdict) -> str:
    """PASS, FAIL or NOT MEASURED."""
    return "NOT MEASURED" if verdict is None else ("PASS" if verdict else "FAIL")


def exit_code(checks: Mapping[str, Verdict]) -> int:
    """0 when there are checks and every one is PASS, else 1."""
    return 0 if checks and all(verdict_of(v) is True for v in checks.values()) else 1


def report_verdicts(checks: Mapping[str, Verdict], *, json_mode: bool, file: IO[str] | None = None) -> int:
    """Print one ``  PASS  name`` (FAIL, NOT MEASURED) line per check, unless ``json_mode`` (the JSON the tool
    prints holds them: true, false, null); returns the tool's exit code (:func:`exit_code`)."""
    if not json_mode:
        for name, verdict in checks.items():
            print(f"  {label(verdict)}  {name}", file=file or sys.stdout)
    return exit_code(checks)


def measured(value: float | None) -> bool:
    """Whether a figure was measured: not None and not NaN (an infinity is measured: nothing found)."""
    return value is not None and not math.isnan(float(value))


def at_most(value: float | None, limit: float) -> Verdict:
    """value <= limit, NOT MEASURED when the value is missing or NaN."""
    return bool(value <= limit) if measured(value) else None


def at_least(value: float | None, limit: float) -> Verdict:
    """value >= limit, NOT MEASURED when the value is missing or NaN."""
    return bool(value >= limit) if measured(value) else None


def every(verdicts: Iterable[Verdict]) -> Verdict:
    """All of them (three-valued): FAIL when any fails, else NOT MEASURED when any is, else PASS; an empty
    list is NOT MEASURED."""
    verdicts = [verdict_of(v) for v in verdicts]
    if any(v is False for v in verdicts):
        return False
    if not verdicts or any(v is None for v in verdicts):
        return None
    return True


def over_runs(values: Iterable[T], passes: Callable[[T], Verdict], *, complete: bool = True) -> Verdict:
    """A check over the measured runs' values: FAIL when one misses; else NOT MEASURED when there are none or
    not every run was measured (``complete`` False: a run failed or is missing); else PASS."""
    verdict = every(passes(v) for v in values)
    if verdict is False:
        return False
    return verdict if complete else None
