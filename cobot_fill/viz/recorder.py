"""A run as a rerun recording: the paper's Fig. 9 traces, the FSM, the camera, the grid, the 3D scene.

Entities (timeline ``sim``, sim time):

- ``plots/position/desired``, ``plots/position/measured``: TCP position x, y, z in R [m];
  ``plots/force``: the observer's F_ext x, y, z [N] (Franka sign); ``plots/stiffness``: the diagonal of
  the translational stiffness K in R [N/m]. Each row holds the three axes (series named x, y, z).
- ``fsm/state``: a text entry per state change; ``plots/fsm_state``: the state's index.
- ``camera/rgb``, ``camera/depth``: the frame of each perception request.
- ``grid/occupancy`` (image, a pixel per cell, row 0 at the top), ``grid/goal``, ``grid/start``
  (boxes, in cells) and ``grid/u`` (arrow from the start's centre to the goal's).
- ``world/box`` (transform of B and the inner floor), ``world/robot`` (the arm's skeleton),
  ``world/items`` (item centres), ``world/human`` (the hand), at a decimated rate.

Time series are buffered and sent in columns (one ``send_columns`` call per entity every few thousand
rows): logging a row at a time would cost more than the 1 kHz loop itself.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

#: Time-series entities and their series names.
SERIES = {
    "plots/position/desired": ("x desired", "y desired", "z desired"),
    "plots/position/measured": ("x measured", "y measured", "z measured"),
    "plots/force": ("Fx", "Fy", "Fz"),
    "plots/stiffness": ("Kx", "Ky", "Kz"),
}
ENTITIES = (*SERIES, "plots/fsm_state", "fsm/state", "camera/rgb", "camera/depth", "grid/occupancy", "grid/goal",
            "grid/start", "grid/u", "world/box", "world/robot", "world/items")
TIMELINE = "sim"
FLUSH_ROWS = 5000


def _rerun():
    import rerun as rr

    return rr


class RunRecorder:
    """Writes one run to ``path`` (an .rrd file) and/or a spawned viewer."""

    def __init__(self, *, path: str | Path | None = None, spawn: bool = False, application_id: str = "cobot_fill",
                 recording_id: str | None = None, states: Sequence[str] = ()) -> None:
        rr = _rerun()
        if path is None and not spawn:
            raise ValueError("a recording needs a path or spawn=True")
        self.rr = rr
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id)
        if path is not None and spawn:
            self.rec.spawn(connect=False)  # start a viewer, then stream to it and to the file
            self.rec.set_sinks(rr.FileSink(str(path)), rr.GrpcSink())
        elif path is not None:
            self.rec.save(str(path))
        else:
            self.rec.spawn()
        self.path = None if path is None else Path(path)
        self.states = list(states)
        self._times: list[float] = []
        self._rows: dict[str, list[NDArray[np.float64]]] = {name: [] for name in SERIES}
        self._state_times: list[float] = []
        self._state_values: list[float] = []
        for name, labels in SERIES.items():
            self.rec.log(name, rr.SeriesLines(names=list(labels)), static=True)
        self.rec.log("plots/fsm_state", rr.SeriesLines(names=["state"]), static=True)
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self.rows_logged = 0

    # ----- time series -----

    def add_sample(self, time_s: float, desired: NDArray[np.float64], measured: NDArray[np.float64],
                   force: NDArray[np.float64], stiffness_diag: NDArray[np.float64]) -> None:
        """One row of the Fig. 9 traces (buffered)."""
        self._times.append(time_s)
        rows = self._rows
        # Copies: callers may hand in views of arrays they update in place.
        rows["plots/position/desired"].append(np.array(desired, dtype=float))
        rows["plots/position/measured"].append(np.array(measured, dtype=float))
        rows["plots/force"].append(np.array(force, dtype=float))
        rows["plots/stiffness"].append(np.array(stiffness_diag, dtype=float))
        if len(self._times) >= FLUSH_ROWS:
            self.flush()

    def flush(self) -> None:
        """Send the buffered rows."""
        rr = self.rr
        if self._times:
            times = rr.TimeColumn(TIMELINE, duration=np.asarray(self._times))
            for name, rows in self._rows.items():
                self.rec.send_columns(name, indexes=[times], columns=rr.Scalars.columns(scalars=np.asarray(rows)))
                rows.clear()
            self.rows_logged += len(self._times)
            self._times.clear()
        if self._state_times:
            times = rr.TimeColumn(TIMELINE, duration=np.asarray(self._state_times))
            self.rec.send_columns("plots/fsm_state", indexes=[times],
                                  columns=rr.Scalars.columns(scalars=np.asarray(self._state_values)))
            self._state_times.clear()
            self._state_values.clear()

    # ----- events -----

    def _at(self, time_s: float) -> None:
        self.rec.set_time(TIMELINE, duration=time_s)

    def log_state(self, time_s: float, state: str, note: str = "") -> None:
        self._at(time_s)
        self.rec.log("fsm/state", self.rr.TextLog(f"{state}{': ' + note if note else ''}"))
        self._state_times.append(time_s)
        self._state_values.append(float(self.states.index(state)) if state in self.states else -1.0)

    def log_text(self, time_s: float, entity: str, text: str, level: str = "INFO") -> None:
        self._at(time_s)
        self.rec.log(entity, self.rr.TextLog(text, level=level))

    def log_frame(self, time_s: float, rgb: NDArray[np.uint8] | None, depth: NDArray[np.float32] | None) -> None:
        rr = self.rr
        self._at(time_s)
        # JPEG for the colour image and millimetres in 16 bits for depth: a tenth of the raw bytes to encode
        # and write (the recording's cost is mostly its images).
        if rgb is not None:
            self.rec.log("camera/rgb", rr.Image(rgb).compress(jpeg_quality=90))
        if depth is not None:
            millimetres = np.clip(np.nan_to_num(depth) * 1000.0, 0, 65535).astype(np.uint16)
            self.rec.log("camera/depth", rr.DepthImage(millimetres, meter=1000.0))

    def log_grid(self, time_s: float, probabilities: NDArray[np.float64], *, goal_cell=None, start_cell=None,
                 size_cells: int = 0) -> None:
        """The grid as a grey image (white = occupied), one pixel per cell, with the goal (green square),
        the start (red square) and u (black arrow from the start's centre to the goal's)."""
        rr = self.rr
        self._at(time_s)
        image = np.clip(probabilities * 255.0, 0, 255).astype(np.uint8)
        self.rec.log("grid/occupancy", rr.Image(image))
        if goal_cell is None:
            self.rec.log("grid/goal", rr.Clear(recursive=False))
            self.rec.log("grid/start", rr.Clear(recursive=False))
            self.rec.log("grid/u", rr.Clear(recursive=False))
            return
        (gr, gc), (sr, sc) = goal_cell, start_cell
        self.rec.log("grid/goal", rr.Boxes2D(mins=[[gc, gr]], sizes=[[size_cells, size_cells]], colors=[[0, 200, 0]],
                                             labels=["goal"]))
        self.rec.log("grid/start", rr.Boxes2D(mins=[[sc, sr]], sizes=[[size_cells, size_cells]],
                                              colors=[[220, 0, 0]], labels=["start"]))
        half = size_cells / 2
        origin = [sc + half, sr + half]
        self.rec.log("grid/u", rr.Arrows2D(origins=[origin], vectors=[[gc - sc, gr - sr]], colors=[[0, 0, 0]]))

    def log_box(self, time_s: float, box_in_robot: NDArray[np.float64], inner_size_m: tuple[float, float],
                wall_height_m: float) -> None:
        rr = self.rr
        self._at(time_s)
        length, width = inner_size_m
        self.rec.log("world/box", rr.Transform3D(translation=box_in_robot[:3, 3], mat3x3=box_in_robot[:3, :3]))
        self.rec.log("world/box/inner", rr.Boxes3D(centers=[[length / 2, width / 2, wall_height_m / 2]],
                                                   half_sizes=[[length / 2, width / 2, wall_height_m / 2]],
                                                   colors=[[180, 140, 90]]))

    def log_scene(self, time_s: float, robot_skeleton: NDArray[np.float64], items: NDArray[np.float64],
                  item_radius_m: float, item_height_m: float, hand: NDArray[np.float64] | None = None) -> None:
        """The robot (skeleton as a line strip), the items (cylinders at their centres), the human hand."""
        rr = self.rr
        self._at(time_s)
        self.rec.log("world/robot", rr.LineStrips3D([robot_skeleton], radii=[0.03], colors=[[230, 230, 230]]))
        if len(items):
            self.rec.log("world/items", rr.Cylinders3D(lengths=np.full(len(items), item_height_m),
                                                       radii=np.full(len(items), item_radius_m), centers=items,
                                                       colors=[[110, 115, 130]]))
        if hand is not None:
            self.rec.log("world/human", rr.Points3D([hand], radii=[0.045], colors=[[220, 170, 130]]))

    def close(self) -> None:
        self.flush()
        self.rec.flush()
        self.rec.disconnect()


def read_series(path: str | Path) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """The time series of a recording: entity -> (times [s], values (N x k)), read back with rerun's own
    reader."""
    from rerun.chunk import RrdReader

    out: dict[str, tuple[list, list]] = {}
    for chunk in RrdReader(str(path)).stream():
        entity = str(chunk.entity_path).lstrip("/")
        if not entity.startswith("plots/"):
            continue
        batch = chunk.to_record_batch()
        names = batch.schema.names
        scalar_columns = [n for n in names if n.endswith("Scalars:scalars") or n.endswith(":scalars")]
        if TIMELINE not in names or not scalar_columns:
            continue
        import pyarrow as pa

        times = batch.column(TIMELINE).cast(pa.int64()).to_pylist()  # nanoseconds of the duration timeline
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


__all__ = ["ENTITIES", "RunRecorder", "SERIES", "read_series"]
