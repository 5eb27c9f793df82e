"""Reading a recording back with rerun's own reader (``rerun.chunk.RrdReader``): the time series, the FSM
states, images and points, for plots and tests. Times are sim seconds."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from cobot_fill.viz.recorder import TIMELINE


def _batches(path: str | Path, prefix: str = "") -> Iterator[tuple[str, object]]:
    """(entity path without the leading '/', record batch) of every chunk whose entity starts with
    ``prefix``."""
    from rerun.chunk import RrdReader

    for chunk in RrdReader(str(path)).stream():
        entity = str(chunk.entity_path).lstrip("/")
        if entity.startswith(prefix):
            yield entity, chunk.to_record_batch()


def read_rows(path: str | Path, entity: str, component: str) -> list[tuple[float, object]]:
    """(time, value) of every row of ``entity`` that holds ``component`` (e.g. ``"Points2D:positions"``),
    in time order; the value is the row's list as pyarrow gives it."""
    import pyarrow as pa

    rows = []
    for name, batch in _batches(path, entity):
        names = batch.schema.names
        if name != entity or TIMELINE not in names or component not in names:
            continue
        times = batch.column(TIMELINE).cast(pa.int64()).to_pylist()  # nanoseconds of the duration timeline
        for t, value in zip(times, batch.column(component).to_pylist(), strict=True):
            if t is not None and value is not None:
                rows.append((t * 1e-9, value))
    rows.sort(key=lambda row: row[0])
    return rows


def read_series(path: str | Path) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """The time series of a recording: entity -> (times [s], values (N x k))."""
    import pyarrow as pa

    out: dict[str, tuple[list, list]] = {}
    for entity, batch in _batches(path, "plots/"):
        names = batch.schema.names
        scalar_columns = [n for n in names if n.endswith(":scalars")]
        if TIMELINE not in names or not scalar_columns:
            continue
        times = batch.column(TIMELINE).cast(pa.int64()).to_pylist()
        values = batch.column(scalar_columns[0]).to_pylist()
        bucket = out.setdefault(entity, ([], []))
        for t, v in zip(times, values, strict=True):
            if t is None or v is None:
                continue
            bucket[0].append(t * 1e-9)
            bucket[1].append(v)
    result = {}
    for entity, (times, values) in out.items():
        order = np.argsort(times, kind="stable")
        result[entity] = (np.asarray(times)[order], np.asarray(values, dtype=float)[order])
    return result


def read_states(path: str | Path) -> list[tuple[float, str]]:
    """The FSM states entered, (time, state), in order."""
    return [(t, value[0]) for t, value in read_rows(path, "fsm/phase", "StateChange:state") if value]


def state_intervals(states: list[tuple[float, str]], end_s: float) -> list[tuple[float, float, str]]:
    """(start, end, state) of each stretch of one state; the last lasts until ``end_s``."""
    return [(t, states[k + 1][0] if k + 1 < len(states) else end_s, state) for k, (t, state) in enumerate(states)]


def read_images(path: str | Path, entity: str) -> list[tuple[float, NDArray[np.uint8]]]:
    """The images of ``entity``, (time, array): JPEG-encoded ones decoded (RGB), raw 8-bit ones reshaped."""
    import cv2

    rows = read_rows(path, entity, "EncodedImage:blob")
    if rows:
        out = []
        for t, blobs in rows:
            bgr = cv2.imdecode(np.asarray(blobs[0], dtype=np.uint8), cv2.IMREAD_COLOR)
            out.append((t, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)))
        return out
    buffers = read_rows(path, entity, "Image:buffer")
    formats = dict(read_rows(path, entity, "Image:format"))
    out = []
    for t, buffer in buffers:
        fmt = formats[t][0]
        data = np.asarray(buffer[0], dtype=np.uint8)
        channels = data.size // (fmt["width"] * fmt["height"])
        shape = (fmt["height"], fmt["width"]) if channels == 1 else (fmt["height"], fmt["width"], channels)
        out.append((t, data.reshape(shape)))
    return out


def read_blueprint_views(path: str | Path) -> list[tuple[str, str, str]]:
    """The views of the blueprint a recording opens with: (kind, name, origin) each, e.g.
    ``("TimeSeries", "stiffness [N/m]", "/plots/stiffness")``; empty without a blueprint."""
    from rerun.chunk import RrdReader

    reader = RrdReader(str(path))
    views = []
    for store in reader.blueprints():
        for chunk in reader.stream(store=store):
            entity = str(chunk.entity_path)
            if not entity.startswith("/view/") or entity.endswith("/ViewContents"):
                continue
            batch = chunk.to_record_batch()
            names = batch.schema.names
            if "ViewBlueprint:class_identifier" not in names:
                continue
            column = {n: batch.column(n).to_pylist()[-1] for n in ("ViewBlueprint:class_identifier",
                                                                   "ViewBlueprint:display_name",
                                                                   "ViewBlueprint:space_origin") if n in names}
            views.append(tuple((column.get(n) or [""])[0] for n in ("ViewBlueprint:class_identifier",
                                                                      "ViewBlueprint:display_name",
                                                                      "ViewBlueprint:space_origin")))
    return views


__all__ = ["read_blueprint_views", "read_images", "read_rows", "read_series", "read_states", "state_intervals"]
