"""Where a run's sim time goes, phase by phase of the cycle (``docs/performance.md``): the primitives and the
FSM say which phase they are in (``with runner.phase("to_pick"): ...``), the clock books the time."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager

#: The phase of sim time spent in none of the named ones.
OTHER_PHASE = "other"


class PhaseClock:
    """Sim time booked to named phases; a phase inside another is booked to itself alone, the outer one goes
    on after it. ``now()``: the sim clock [s]."""

    def __init__(self, now: Callable[[], float]) -> None:
        self._now = now
        self._booked: Counter = Counter()
        self.current = OTHER_PHASE
        """The phase running now."""
        self._since = now()

    @contextmanager
    def __call__(self, name: str) -> Iterator[None]:
        outer = self.current
        self._switch(name)
        try:
            yield
        finally:
            self._switch(outer)

    def _switch(self, name: str) -> None:
        now = self._now()
        self._booked[self.current] += now - self._since
        self.current, self._since = name, now

    def times(self) -> dict[str, float]:
        """Sim time booked to each phase so far [s] (what ran in none is :data:`OTHER_PHASE`)."""
        times = Counter(self._booked)
        times[self.current] += self._now() - self._since
        return {name: t for name, t in times.items() if t > 0.0}


__all__ = ["OTHER_PHASE", "PhaseClock"]
