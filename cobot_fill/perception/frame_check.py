"""Whether a camera frame is fit to use (``docs/faults.md``): perception checks its own frames before it reads
them, and the caller looks again when one is not.

A frame is *stale* when it is older than the camera's rate and latency allow (a dropped frame: the driver
handed out its last frame again); *frozen* when its stamp is new but its depth is the last frame's, pixel for
pixel (a stuck stream: a live sensor's noise never repeats a frame); *holed* when more than
``max_invalid_fraction`` of its depth pixels are invalid (NaN or 0: a reflective or dark surface, a saturated
sensor). A frame that passes has its NaN pixels set to 0, the invalid value the rest of perception skips.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from cobot_fill.perception.camera import RGBDFrame

STALE, FROZEN, HOLED = "stale frame", "frozen frame", "depth holes"
"""The verdicts on a frame unfit to use."""


class FrameCheck:
    """Checks one camera's frames, at each resolution on its own (a frame is compared with the last one of
    its size)."""

    def __init__(self, period_s: float, latency_frames: int, *, max_invalid_fraction: float) -> None:
        self.max_age_s = (latency_frames + 1) * period_s + 1.5e-3
        """The age at delivery beyond which a frame is stale [s]: a fresh one shows the scene its latency and
        less than one more frame period ago, and a tick (asked for in the tick a new frame is taken, the last
        one is still the newest)."""
        self.max_invalid_fraction = max_invalid_fraction
        self._last: dict[tuple[int, int], tuple[RGBDFrame, str | None]] = {}  # the last frame of a size, its verdict
        self.rejected: dict[str, int] = {STALE: 0, FROZEN: 0, HOLED: 0}
        """Frames found unfit so far, by verdict."""

    def verdict(self, frame: RGBDFrame, now_s: float) -> str | None:
        """Why ``frame`` (delivered at sim time ``now_s``) is unfit to use (:data:`STALE`, :data:`FROZEN`,
        :data:`HOLED`), or None when it is fit. The same frame again (its stamp) gets the same verdict."""
        why = self._why(frame, now_s)
        if why is not None:
            self.rejected[why] += 1
        return why

    def _why(self, frame: RGBDFrame, now_s: float) -> str | None:
        if now_s - frame.time_s > self.max_age_s:
            return STALE
        size = frame.depth.shape
        last = self._last.get(size)
        if last is not None and last[0].time_s == frame.time_s:
            return last[1]
        frozen = last is not None and _same_depth(last[0].depth, frame.depth)
        why = FROZEN if frozen else None
        if why is None:
            invalid = frame.depth.size - int(np.count_nonzero(frame.depth > 0.0))  # NaN is not > 0
            why = HOLED if invalid > self.max_invalid_fraction * frame.depth.size else None
        self._last[size] = (frame, why)
        return why


def _same_depth(a: np.ndarray, b: np.ndarray) -> bool:
    if a is b:
        return True
    flat_a, flat_b = a.reshape(-1), b.reshape(-1)
    sample = slice(None, None, 97)  # a live frame's noise differs within the first few samples
    return bool(np.array_equal(flat_a[sample], flat_b[sample], equal_nan=True)
                and np.array_equal(flat_a, flat_b, equal_nan=True))


def without_nan(frame: RGBDFrame) -> RGBDFrame:
    """``frame`` with its NaN depth pixels set to 0 (invalid, as the rest of perception reads it)."""
    depth = frame.depth
    holes = np.isnan(depth)
    if not holes.any():
        return frame
    return replace(frame, depth=np.where(holes, np.float32(0.0), depth))


__all__ = ["FROZEN", "HOLED", "STALE", "FrameCheck", "without_nan"]
