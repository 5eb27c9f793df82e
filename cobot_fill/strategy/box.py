"""The box's geometry in one place: its inner floor, walls and fill height, the grid over its floor, which
points lie over it, and the transforms between R and B for a pose of it (``box_in_robot`` = T_B^R, as
detected or as the simulator has it).

B is at the inner floor's corner, x along the long inner side, y along the short one, z up from the floor
(``docs/architecture.md``, "The cell"). Grids over the floor have rows along B's y and columns along its x,
cell (0, 0) at B's origin.

Two grid shapes, two different quantities:

- :meth:`BoxGeometry.grid_shape`: the *whole* cells that fit the floor, ``floor(side / resolution + 1e-9)``
  per side (the occupancy grid, the fused height map, the strategy's grids, the reference packer, the
  item capacity). A strip narrower than a cell along the far walls is not a cell of its own: perception
  folds its points into the last cell.
- :meth:`BoxGeometry.cover_shape`: the cells that *cover* the floor, ``ceil(side / resolution - 1e-9)``
  (the 2 mm height map of the box): a partial cell along the far walls is a cell, so the map reaches the
  walls. The two agree when a side is a whole number of cells (0.31 m at 1 cm) and differ by one cell
  otherwise (0.305 m: 30 whole cells of 1 cm, 31 covering; 152 and 153 of 2 mm).

The transforms compute ``p @ R.T + t`` (into R) and ``(p - t) @ R`` (into B) on the last axis, for one
point (a 1-D array) or many (an (..., n) array), so that each gives the same bits as the hand-written
forms it replaces: ``R @ p + t``, ``R.T @ (p - t)`` for one point, ``points @ R.T + t`` and the 4x4 product
``T @ [points; 1]`` for many. (The 4x4 product with one homogeneous 4-vector, ``T @ [p, 1]``, rounds
differently in the last bit: it is not used.) Pure NumPy: no simulator, no config import.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: How :meth:`BoxGeometry.contains` treats the rectangle's edges: ``closed`` (low <= x <= high), ``open``
#: (low < x < high) or ``half_open`` (low <= x < high).
Edges = Literal["closed", "open", "half_open"]


def _positive(value: float | None, name: str, *, optional: bool = False) -> float | None:
    if value is None and optional:
        return None
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a positive finite number, got {value}")
    return value


def pose_matrix(rotation: ArrayLike, origin: ArrayLike) -> NDArray[np.float64]:
    """The 4x4 homogeneous transform of a frame with ``rotation`` (3x3) and ``origin`` (3,) in R, e.g. the
    simulator's ``site_pose("box_frame")`` as a ``box_in_robot``."""
    transform = np.eye(4)
    transform[:3, :3], transform[:3, 3] = rotation, origin
    return transform


@dataclass(frozen=True)
class BoxGeometry:
    """The box as the cell knows it a priori: its inner floor ``inner_length_m`` (along B's x) by
    ``inner_width_m`` (along B's y), the walls' height above the inner floor and their thickness, the
    floor's thickness, and how high above the floor the items may stand (``fill_height_m``) [m]. The
    sizes other than the floor's may be None (not known: a box given by its floor alone)."""

    inner_length_m: float
    inner_width_m: float
    wall_height_m: float | None = None
    wall_thickness_m: float | None = None
    floor_thickness_m: float | None = None
    fill_height_m: float | None = None

    def __post_init__(self) -> None:
        for name in ("inner_length_m", "inner_width_m", "wall_height_m", "wall_thickness_m", "floor_thickness_m",
                     "fill_height_m"):
            optional = name not in ("inner_length_m", "inner_width_m")
            object.__setattr__(self, name, _positive(getattr(self, name), name, optional=optional))

    @classmethod
    def from_config(cls, box) -> BoxGeometry:
        """The geometry of the config's box section (``config.scene.box``, read by attribute only): its
        fill height is the section's, or the wall tops' when it has none (as ``ScenarioConfig.fill_height_m``)."""
        fill = getattr(box, "fill_height_m", None)
        return cls(box.inner_length_m, box.inner_width_m, box.wall_height_m, box.wall_thickness_m,
                   box.floor_thickness_m, box.wall_height_m if fill is None else fill)

    # ----- the inner floor -----

    @property
    def size_xy(self) -> tuple[float, float]:
        """(inner length along B's x, inner width along B's y) [m]."""
        return (self.inner_length_m, self.inner_width_m)

    @property
    def center_xy(self) -> tuple[float, float]:
        """The inner floor's centre in B [m]."""
        return (self.inner_length_m / 2, self.inner_width_m / 2)

    @property
    def area_m2(self) -> float:
        """The inner floor's area [m^2]."""
        return self.inner_length_m * self.inner_width_m

    @property
    def is_square(self) -> bool:
        """Whether the inner floor is square (to 1 nm): the box then looks the same turned a quarter turn."""
        return abs(self.inner_length_m - self.inner_width_m) < 1e-9

    def grid_shape(self, resolution_m: float) -> tuple[int, int]:
        """(rows, cols) of the whole cells of ``resolution_m`` [m] that fit the inner floor (rows along B's y):
        ``floor(side / resolution + 1e-9)`` (the module docstring)."""
        resolution_m = _positive(resolution_m, "resolution_m")
        return (int(math.floor(self.inner_width_m / resolution_m + 1e-9)),
                int(math.floor(self.inner_length_m / resolution_m + 1e-9)))

    def cover_shape(self, resolution_m: float) -> tuple[int, int]:
        """(rows, cols) of the cells of ``resolution_m`` [m] that cover the inner floor, a partial cell along
        the far walls included: ``ceil(side / resolution - 1e-9)`` (the module docstring)."""
        resolution_m = _positive(resolution_m, "resolution_m")
        return (int(math.ceil(self.inner_width_m / resolution_m - 1e-9)),
                int(math.ceil(self.inner_length_m / resolution_m - 1e-9)))

    def contains(self, points_xy: ArrayLike, margin_m: float | ArrayLike = 0.0, *,
                 edges: Edges = "closed") -> bool | NDArray[np.bool_]:
        """Whether each point (x, y in B [m], the last axis; more components are ignored) lies over the inner
        floor grown by ``margin_m`` on every side (negative: inset from the walls; an array: one margin per
        point), its edges as ``edges`` says. One point: a bool; many: an array of them."""
        points = np.asarray(points_xy, dtype=float)
        x, y = points[..., 0], points[..., 1]
        low = 0.0 - margin_m
        high_x, high_y = self.inner_length_m + margin_m, self.inner_width_m + margin_m
        if edges == "closed":
            inside = (low <= x) & (x <= high_x) & (low <= y) & (y <= high_y)
        elif edges == "open":
            inside = (low < x) & (x < high_x) & (low < y) & (y < high_y)
        elif edges == "half_open":
            inside = (low <= x) & (x < high_x) & (low <= y) & (y < high_y)
        else:
            raise ValueError(f"edges must be 'closed', 'open' or 'half_open', got {edges!r}")
        return bool(inside) if points.ndim == 1 else inside

    def corners_xy(self, margin_m: float = 0.0) -> NDArray[np.float64]:
        """The inner floor's corners grown by ``margin_m`` (negative: inset), (4, 2) in B [m], counter-
        clockwise from B's origin: (0, 0), (L, 0), (L, W), (0, W) for a zero margin."""
        low = 0.0 - margin_m
        high_x, high_y = self.inner_length_m + margin_m, self.inner_width_m + margin_m
        return np.array([[low, low], [high_x, low], [high_x, high_y], [low, high_y]])

    def pose_in_robot(self, center_xy: ArrayLike, yaw_rad: float, floor_z_m: float = 0.0) -> NDArray[np.float64]:
        """T_B^R of the box standing upright with its inner floor's centre at ``center_xy`` in R [m], turned by
        ``yaw_rad`` about R's z (B's x at that yaw), its inner floor at height ``floor_z_m`` [m]."""
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        rotation = np.array([[c, -s], [s, c]])
        origin = np.asarray(center_xy, dtype=float) + rotation @ [-self.inner_length_m / 2, -self.inner_width_m / 2]
        transform = np.eye(4)
        transform[:3, :3] = np.array([[rotation[0, 0], rotation[0, 1], 0.0], [rotation[1, 0], rotation[1, 1], 0.0],
                                      [0.0, 0.0, 1.0]])
        transform[:3, 3] = (origin[0], origin[1], floor_z_m)
        return transform

    # ----- between R and B (a pose of the box: T_B^R, 4x4) -----
    # Points and vectors on the last axis: 3 components (in B / in R), or 2 (x, y in the floor plane, for a
    # box standing upright: B's z along R's z, as every detected pose is).

    @staticmethod
    def to_box(points_in_robot: ArrayLike, box_in_robot: NDArray[np.float64]) -> NDArray[np.float64]:
        """Points in R [m] -> in B: ``(p - t) @ R``."""
        points = np.asarray(points_in_robot, dtype=float)
        n = points.shape[-1]
        return (points - box_in_robot[:n, 3]) @ box_in_robot[:n, :n]

    @staticmethod
    def to_robot(points_in_box: ArrayLike, box_in_robot: NDArray[np.float64]) -> NDArray[np.float64]:
        """Points in B [m] -> in R: ``p @ R.T + t``."""
        points = np.asarray(points_in_box, dtype=float)
        n = points.shape[-1]
        return points @ box_in_robot[:n, :n].T + box_in_robot[:n, 3]

    @staticmethod
    def rotate_to_box(vectors_in_robot: ArrayLike, box_in_robot: NDArray[np.float64]) -> NDArray[np.float64]:
        """Directions in R -> in B (rotation only): ``v @ R``."""
        vectors = np.asarray(vectors_in_robot, dtype=float)
        n = vectors.shape[-1]
        return vectors @ box_in_robot[:n, :n]

    @staticmethod
    def rotate_to_robot(vectors_in_box: ArrayLike, box_in_robot: NDArray[np.float64]) -> NDArray[np.float64]:
        """Directions in B -> in R (rotation only): ``v @ R.T``."""
        vectors = np.asarray(vectors_in_box, dtype=float)
        n = vectors.shape[-1]
        return vectors @ box_in_robot[:n, :n].T

    @staticmethod
    def frame_in_box(frame_in_robot: NDArray[np.float64], box_in_robot: NDArray[np.float64]) -> NDArray[np.float64]:
        """T_F^B = (T_B^R)^-1 T_F^R of a frame F known in R (the camera: its pixels' rays into B)."""
        return np.linalg.inv(box_in_robot) @ frame_in_robot

    @staticmethod
    def box_in_frame(frame_in_robot: NDArray[np.float64], box_in_robot: NDArray[np.float64]) -> NDArray[np.float64]:
        """T_B^F = (T_F^R)^-1 T_B^R: the box seen from a frame F known in R (T_B^C of paper eq. 10)."""
        return np.linalg.inv(frame_in_robot) @ box_in_robot

    @staticmethod
    def from_frame(points_in_frame: ArrayLike, frame_in_robot: NDArray[np.float64],
                   box_in_robot: NDArray[np.float64]) -> NDArray[np.float64]:
        """Points in a frame F known in R (the camera's deprojected pixels, (..., 3)) -> in B [m], through
        :meth:`frame_in_box`."""
        frame_in_box = BoxGeometry.frame_in_box(frame_in_robot, box_in_robot)
        return np.asarray(points_in_frame, dtype=float) @ frame_in_box[:3, :3].T + frame_in_box[:3, 3]


def as_box(box: BoxGeometry | tuple[float, float]) -> BoxGeometry:
    """``box`` itself, or the box of an (inner length, inner width) pair [m] (callers that know the floor
    alone)."""
    return box if isinstance(box, BoxGeometry) else BoxGeometry(float(box[0]), float(box[1]))


__all__ = ["BoxGeometry", "Edges", "as_box", "pose_matrix"]
