"""The seeded item stream: which kind each item the conveyor brings is of, drawn from the scenario's seed.

:meth:`cobot_fill.config.items.ItemsConfig.stream` gives it for a scenario's ``scene.items``; this module
is the drawing itself, on plain numbers (the kinds' weights), so that it is one function to read and to
test. Pure NumPy: no schema, no simulator.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: The stream's own ``spawn_key`` under the scenario's seed, apart from the camera's noise (1, 2) and the
#: items' jitter on the belt (5): ``SeedSequence(seed, spawn_key=(4,))``.
STREAM_SPAWN_KEY = 4
#: The orders of a stream (``scene.items.order``).
ORDERS = ("random", "cycle")


def kind_stream(weights: Sequence[float], count: int, order: str, seed: int) -> tuple[int, ...]:
    """The kind (an index into ``weights``, one relative share [-] per kind) of each of ``count`` items, in
    the order the conveyor brings them: all the first with one kind; ``cycle``: the kinds in turn;
    ``random``: each drawn with probability weight / sum of the weights from
    ``SeedSequence(seed, spawn_key=(STREAM_SPAWN_KEY,))``, the same stream for the same seed."""
    if not weights:
        raise ValueError("kind_stream: no kinds to draw from")
    if order not in ORDERS:
        raise ValueError(f"kind_stream: order {order!r} is not one of {ORDERS}")
    if len(weights) == 1:
        return (0,) * count
    if order == "cycle":
        return tuple(k % len(weights) for k in range(count))
    shares = np.array(weights, dtype=float)
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(STREAM_SPAWN_KEY,)))
    return tuple(int(k) for k in rng.choice(len(weights), size=count, p=shares / shares.sum()))


__all__ = ["ORDERS", "STREAM_SPAWN_KEY", "kind_stream"]
