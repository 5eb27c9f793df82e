"""A run as a rerun recording: the paper's Fig. 9 traces, the FSM, the camera, the grids, the 3D scene,
and a blueprint that lays them out like Fig. 9 when the recording is opened (``rerun run.rrd``).

Entities (timeline ``sim``, sim time):

- ``plots/position/desired``, ``plots/position/measured``: TCP position x, y, z in R [m];
  ``plots/force``: the observer's F_ext x, y, z [N] (Franka sign); ``plots/force/threshold``: where F_ext
  meets the running contact-detection motion's test on each axis of R (bias + threshold; NaN where no
  axis of R is tested); ``plots/stiffness``: the diagonal of the translational stiffness K in R [N/m].
  Each row holds the three axes (series named x, y, z).
- ``fsm/phase``: the FSM state (a state change per transition, coloured like the paper's Fig. 9:
  picking light red, moving to the start light green, placing light blue); ``fsm/state``: a text entry
  per transition with its note.
- ``camera/rgb``, ``camera/depth``: the frame of each perception request; ``camera/plan/goal``,
  ``camera/plan/start`` (squares) and ``camera/plan/u`` (arrow) of each plan drawn into the image;
  ``camera/items``: the items detected when reorganizing (green: already reorganized).
- ``grid/occupancy`` (OG: image, a pixel per cell, row 0 at the top), ``grid/goal``, ``grid/start``
  (boxes, in cells) and ``grid/u`` (arrow from the start's centre to the goal's); when reorganizing
  also ``grid_star/occupancy`` (OG*, the grid Alg. 2 planned on) with the same overlays; in a box filled
  in layers the grid is the one the plan was made on: the layer's (``docs/strategy.md``, "Layers").
- ``heightmap/heights`` (a box filled in layers: the fused height map as a depth image, a pixel per grid
  cell, millimetres above the floor) and ``heightmap/confidence``; ``world/box/heightmap``: the same
  heights in 3D, a point per cell over the box's floor.
- ``world/box`` (transform of B and the inner floor), ``world/robot`` (the arm's skeleton),
  ``world/items`` (the cylinders' centres), ``world/cartons`` (the cartons' poses), ``world/human`` (the
  hand), at a decimated rate.

Time series and the 3D scene are buffered and sent in columns (one ``send_columns`` call per entity every
few thousand rows, or hundred scenes): logging a row at a time would cost more than the 1 kHz loop itself
(a ``log`` call is 0.1-0.2 ms, and about 1 ms in a running simulation). Their styles (colours, the
robot's line and the hand's radius) are logged once, static; each item carries its own size.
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
    "plots/force/threshold": ("Fx threshold", "Fy threshold", "Fz threshold"),
    "plots/stiffness": ("Kx", "Ky", "Kz"),
}
#: Colours of the x, y, z series (RGB), and their lighter versions for targets and thresholds.
SERIES_COLORS = ((214, 39, 40), (44, 160, 44), (31, 119, 180))
SERIES_COLORS_LIGHT = ((255, 152, 150), (152, 223, 138), (174, 199, 232))
#: The FSM states' colours (RGBA) in the recording and the plots: the paper's Fig. 9 shading.
PHASE_COLORS = {
    "pick_from_conveyor": (255, 190, 190, 255),
    "pick_from_box": (255, 190, 190, 255),
    "move_to_start_pose": (190, 235, 190, 255),
    "place": (185, 210, 255, 255),
    "wait_for_static_scene": (230, 230, 230, 255),
    "box_full": (210, 210, 210, 255),
    "done": (160, 160, 160, 255),
}
ENTITIES = (*SERIES, "fsm/phase", "fsm/state", "camera/rgb", "camera/depth", "camera/plan/goal", "camera/plan/start",
            "camera/plan/u", "camera/items", "grid/occupancy", "grid/goal", "grid/start", "grid/u",
            "grid_star/occupancy", "world/box", "world/robot", "world/items")
TIMELINE = "sim"
FLUSH_ROWS = 5000
#: Scenes buffered before they are sent.
FLUSH_SCENES = 200


def _rerun():
    import rerun as rr

    return rr


def blueprint(*, reorganize: bool = False, layered: bool = False):
    """The layout a recording opens with: the Fig. 9 panels (FSM state, TCP position, F_ext with the
    contact thresholds, stiffness) over sim time on the left; the camera with the plan, the grid (and OG*
    when reorganizing) and the 3D cell on the right."""
    import rerun.blueprint as rrb

    grids = [rrb.Spatial2DView(origin="/grid", name="occupancy grid OG: goal, start, u")]
    if reorganize:
        grids.append(rrb.Spatial2DView(origin="/grid_star", name="OG* (Alg. 2)"))
    if layered:
        grids.append(rrb.Spatial2DView(origin="/heightmap", contents=["$origin/heights"],
                                       name="height map [mm above the floor]"))
    # The four panels show the whole run, like the paper's figure (zoom in on any of them).
    whole_run = rrb.TimeRange(start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite())

    def axis():
        return rrb.TimeAxis(link=rrb.components.LinkAxis.Independent, view_range=whole_run)

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.StateTimelineView(origin="/fsm", name="FSM state", time_view=axis()),
                rrb.TimeSeriesView(origin="/plots/position", name="TCP position in R [m]: desired, measured",
                                   axis_x=axis()),
                rrb.TimeSeriesView(origin="/plots/force", name="F_ext [N] and contact thresholds", axis_x=axis()),
                rrb.TimeSeriesView(origin="/plots/stiffness", name="stiffness [N/m]", axis_x=axis()),
                row_shares=[1, 3, 3, 3],
            ),
            rrb.Vertical(
                rrb.Horizontal(
                    rrb.Spatial2DView(origin="/camera", contents=["$origin/rgb", "$origin/plan/**", "$origin/items"],
                                      name="camera: the plan and the items"),
                    *grids,
                ),
                rrb.Spatial3DView(origin="/world", name="the cell"),
                row_shares=[1, 1],
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


class RunRecorder:
    """Writes one run to ``path`` (an .rrd file) and/or a spawned viewer, with :func:`blueprint`."""

    def __init__(self, *, path: str | Path | None = None, spawn: bool = False, application_id: str = "cobot_fill",
                 recording_id: str | None = None, reorganize: bool = False, layered: bool = False) -> None:
        rr = _rerun()
        if path is None and not spawn:
            raise ValueError("a recording needs a path or spawn=True")
        self.rr = rr
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id)
        layout = blueprint(reorganize=reorganize, layered=layered)
        if path is not None and spawn:
            self.rec.spawn(connect=False)  # start a viewer, then stream to it and to the file
            self.rec.set_sinks(rr.FileSink(str(path)), rr.GrpcSink())
            self.rec.send_blueprint(layout)
        elif path is not None:
            self.rec.save(str(path), default_blueprint=layout)
        else:
            self.rec.spawn(default_blueprint=layout)
        self.path = None if path is None else Path(path)
        self._times: list[float] = []
        self._rows: dict[str, list[NDArray[np.float64]]] = {name: [] for name in SERIES}
        for name, labels in SERIES.items():
            # x red, y green, z blue, as in the paper's Fig. 9; desired and thresholds lighter and thinner.
            light = name.endswith(("desired", "threshold"))
            colors = SERIES_COLORS_LIGHT if light else SERIES_COLORS
            self.rec.log(name, rr.SeriesLines(names=list(labels), colors=[list(c) for c in colors],
                                              widths=[1.0 if light else 1.5] * 3), static=True)
        self.rec.log("fsm/phase", rr.StateConfiguration(values=list(PHASE_COLORS),
                                                        colors=[list(c) for c in PHASE_COLORS.values()]), static=True)
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self.rec.log("world/robot", rr.LineStrips3D.from_fields(radii=[0.03], colors=[[230, 230, 230]]), static=True)
        self.rec.log("world/human", rr.Points3D.from_fields(radii=[0.045], colors=[[220, 170, 130]]), static=True)
        self.rec.log("world/items", rr.Cylinders3D.from_fields(colors=[[110, 115, 130]]), static=True)
        self.rec.log("world/cartons", rr.Boxes3D.from_fields(colors=[[150, 112, 72]], fill_mode="solid"), static=True)
        self.rows_logged = 0
        self._scenes: dict[str, tuple[list[float], list[NDArray[np.float64]]]] = {
            "world/robot": ([], []), "world/items": ([], []), "world/cartons": ([], []), "world/human": ([], [])}

    # ----- time series -----

    def add_sample(self, time_s: float, desired: NDArray[np.float64], measured: NDArray[np.float64],
                   force: NDArray[np.float64], threshold: NDArray[np.float64],
                   stiffness_diag: NDArray[np.float64]) -> None:
        """One row of the Fig. 9 traces (buffered)."""
        self._times.append(time_s)
        rows = self._rows
        # Copies: callers may hand in views of arrays they update in place.
        rows["plots/position/desired"].append(np.array(desired, dtype=float))
        rows["plots/position/measured"].append(np.array(measured, dtype=float))
        rows["plots/force"].append(np.array(force, dtype=float))
        rows["plots/force/threshold"].append(np.array(threshold, dtype=float))
        rows["plots/stiffness"].append(np.array(stiffness_diag, dtype=float))
        if len(self._times) >= FLUSH_ROWS:
            self.flush()

    def flush(self) -> None:
        """Send the buffered rows and scenes."""
        rr = self.rr
        self._flush_scenes()
        if self._times:
            times = rr.TimeColumn(TIMELINE, duration=np.asarray(self._times))
            for name, rows in self._rows.items():
                self.rec.send_columns(name, indexes=[times], columns=rr.Scalars.columns(scalars=np.asarray(rows)))
                rows.clear()
            self.rows_logged += len(self._times)
            self._times.clear()

    # ----- events -----

    def _at(self, time_s: float) -> None:
        self.rec.set_time(TIMELINE, duration=time_s)

    def log_state(self, time_s: float, state: str, note: str = "") -> None:
        """A transition (``note`` empty) or a note about the current state."""
        self._at(time_s)
        self.rec.log("fsm/state", self.rr.TextLog(f"{state}{': ' + note if note else ''}"))
        if not note:
            self.rec.log("fsm/phase", self.rr.StateChange(state=state))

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

    def log_grid(self, time_s: float, probabilities: NDArray[np.float64], *, root: str = "grid", goal_cell=None,
                 start_cell=None, size_rc: tuple[int, int] = (0, 0)) -> None:
        """A grid under ``root`` (``grid``: OG, ``grid_star``: OG*) as a grey image (white = occupied), one
        pixel per cell, with the goal (green square), the start (red square) and u (black arrow from the
        start's centre to the goal's)."""
        rr = self.rr
        self._at(time_s)
        image = np.clip(probabilities * 255.0, 0, 255).astype(np.uint8)
        self.rec.log(f"{root}/occupancy", rr.Image(image))
        if goal_cell is None:
            for name in ("goal", "start", "u"):
                self.rec.log(f"{root}/{name}", rr.Clear(recursive=False))
            return
        (gr, gc), (sr, sc), (size_r, size_c) = goal_cell, start_cell, size_rc
        self.rec.log(f"{root}/goal", rr.Boxes2D(mins=[[gc, gr]], sizes=[[size_c, size_r]],
                                                colors=[[0, 200, 0]], labels=["goal"]))
        self.rec.log(f"{root}/start", rr.Boxes2D(mins=[[sc, sr]], sizes=[[size_c, size_r]],
                                                 colors=[[220, 0, 0]], labels=["start"]))
        self.rec.log(f"{root}/u", rr.Arrows2D(origins=[[sc + size_c / 2, sr + size_r / 2]],
                                              vectors=[[gc - sc, gr - sr]], colors=[[0, 0, 0]]))

    def log_heightmap(self, time_s: float, heights: NDArray[np.float64], confidence: NDArray[np.int64],
                      resolution_m: float) -> None:
        """The fused height map (heights [m] above the floor per grid cell, NaN unseen) as a depth image and
        its confidence, and in 3D over the box's floor (under ``world/box``: in B)."""
        rr = self.rr
        self._at(time_s)
        seen = np.isfinite(heights)
        millimetres = np.clip(np.where(seen, heights, 0.0) * 1000.0, 0, 65535).astype(np.uint16)
        self.rec.log("heightmap/heights", rr.DepthImage(millimetres, meter=1000.0))
        self.rec.log("heightmap/confidence", rr.Image(np.asarray(confidence, dtype=np.uint8)))
        rows, cols = np.nonzero(seen)
        points = np.column_stack([(cols + 0.5) * resolution_m, (rows + 0.5) * resolution_m, heights[rows, cols]])
        self.rec.log("world/box/heightmap", rr.Points3D(points, radii=resolution_m / 3))

    def log_camera_plan(self, time_s: float, goal_px: NDArray[np.float64] | None, start_px: NDArray[np.float64] | None
                        ) -> None:
        """The plan drawn into the camera image: the goal and start squares (4 x 2 pixel corners each,
        None: no plan) and u from the start's centre to the goal's."""
        rr = self.rr
        self._at(time_s)
        if goal_px is None or start_px is None:
            for name in ("goal", "start", "u"):
                self.rec.log(f"camera/plan/{name}", rr.Clear(recursive=False))
            return
        self.rec.log("camera/plan/goal", rr.LineStrips2D([np.vstack([goal_px, goal_px[:1]])], colors=[[0, 200, 0]]))
        self.rec.log("camera/plan/start", rr.LineStrips2D([np.vstack([start_px, start_px[:1]])], colors=[[220, 0, 0]]))
        start, goal = start_px.mean(axis=0), goal_px.mean(axis=0)
        self.rec.log("camera/plan/u", rr.Arrows2D(origins=[start], vectors=[goal - start], colors=[[255, 255, 0]]))

    def log_detected_items(self, time_s: float, pixels: NDArray[np.float64], reorganized: Sequence[bool],
                           radius_px: float) -> None:
        """Items detected in the box (Alg. 2): their centres in the image, green when already reorganized."""
        rr = self.rr
        self._at(time_s)
        colors = [[0, 220, 0] if done else [255, 140, 0] for done in reorganized]
        self.rec.log("camera/items", rr.Points2D(np.reshape(pixels, (-1, 2)), radii=radius_px, colors=colors))

    def log_box(self, time_s: float, box_in_robot: NDArray[np.float64], inner_size_m: tuple[float, float],
                wall_height_m: float) -> None:
        rr = self.rr
        self._at(time_s)
        length, width = inner_size_m
        self.rec.log("world/box", rr.Transform3D(translation=box_in_robot[:3, 3], mat3x3=box_in_robot[:3, :3]))
        self.rec.log("world/box/inner", rr.Boxes3D(centers=[[length / 2, width / 2, wall_height_m / 2]],
                                                   half_sizes=[[length / 2, width / 2, wall_height_m / 2]],
                                                   colors=[[180, 140, 90]]))

    def log_scene(self, time_s: float, robot_skeleton: NDArray[np.float64] | None, items: NDArray[np.float64] | None,
                  hand: NDArray[np.float64] | None = None, *, item_radius_m, item_height_m,
                  cartons: NDArray[np.float64] | None = None) -> None:
        """The robot (skeleton as a line strip), the cylindrical items (cylinders at their centres;
        ``item_radius_m`` and ``item_height_m`` one value or one per item), the cartons (rows of centre,
        half sizes and quaternion x, y, z, w), the human hand (buffered); a part given as None is not
        logged (the viewer keeps showing it as last logged)."""
        if items is not None and len(items):
            # Each item as (centre, height, radius).
            n = len(items)
            items = np.column_stack([items, np.broadcast_to(np.asarray(item_height_m, dtype=float), (n,)),
                                     np.broadcast_to(np.asarray(item_radius_m, dtype=float), (n,))])
        for name, value in (("world/robot", robot_skeleton), ("world/items", items), ("world/cartons", cartons),
                            ("world/human", hand)):
            if value is not None and len(value):
                times, rows = self._scenes[name]
                times.append(time_s)
                rows.append(np.array(value, dtype=float))
        if max(len(times) for times, _ in self._scenes.values()) >= FLUSH_SCENES:
            self._flush_scenes()

    def _flush_scenes(self) -> None:
        rr = self.rr
        for name, (times, rows) in self._scenes.items():
            if not times:
                continue
            index = [rr.TimeColumn(TIMELINE, duration=np.asarray(times))]
            if name == "world/robot":
                columns = rr.LineStrips3D.columns(strips=np.stack(rows))
            elif name == "world/items":
                items = np.concatenate(rows)
                columns = rr.Cylinders3D.columns(centers=items[:, :3], lengths=items[:, 3],
                                                 radii=items[:, 4]).partition([len(r) for r in rows])
            elif name == "world/cartons":
                cartons = np.concatenate(rows)
                columns = rr.Boxes3D.columns(centers=cartons[:, :3], half_sizes=cartons[:, 3:6],
                                             quaternions=cartons[:, 6:10]).partition([len(r) for r in rows])
            else:
                columns = rr.Points3D.columns(positions=np.stack(rows))
            self.rec.send_columns(name, indexes=index, columns=columns)
            times.clear()
            rows.clear()

    def close(self) -> None:
        self.flush()
        self.rec.flush()
        self.rec.disconnect()
