"""The scene as the human sees it: the box, the items in it, the robot's hand — ground truth read from the
simulation's state (a person knows where things are), in R or in the box frame B [m].

It only reads (MjData's arrays): the human's actions (:mod:`.actions`) decide from it, his hand
(:mod:`.hand`) acts. The geometry of the box's cells and spots is :mod:`.queries`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import mujoco
import numpy as np
from numpy.typing import NDArray

from cobot_fill.config.scenario import ScenarioConfig
from cobot_fill.sim import names
from cobot_fill.sim.exceptions import SimError
from cobot_fill.sim.human import queries
from cobot_fill.strategy.footprint import item_cells

#: An item counts as in the box when its centre is within this of the box's inner floor, in B's xy [m] ...
IN_BOX_MARGIN_M = 0.01
#: A ray that meets the robot or the human goes on from this far below the hit [m].
_RAY_STEP_M = 1e-4


class SceneView:
    """What the human sees of the cell (``item_names``: every item of the scene, his supply's included)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, config: ScenarioConfig,
                 item_names: list[str], robot_items: Callable[[], set[int]] = set) -> None:
        """``robot_items``: the items (body ids) the robot's hand touches now (the one it holds): he does not
        lay his hand on those (:meth:`surface_under` looks through them)."""
        self.data = data
        self.config = config
        self.box = config.scene.box
        self.kind = config.scene.items.item_kinds[0]
        """The kind of the human's items (and those in the box at the start): the first."""
        self.item_names = item_names
        self._item_body = {name: model.body(name).id for name in item_names}
        self._item_ids = np.array([self._item_body[name] for name in item_names], dtype=int)
        self._max_height_m = config.scene.items.max_height_m
        self._box_site = model.site(names.BOX_FRAME_SITE).id
        self._box_body = model.body(names.BOX_BODY).id
        self._tcp_site = model.site(names.TCP_SITE).id
        self._model = model
        self._robot_items = robot_items
        self._robot_bodies: dict[str, int] = {}
        # What a ray down to the surface under the hand passes through: the robot (the arm's base and every
        # body below it) and the human's own capsules.
        base = int(model.body_parentid[model.body(names.ARM_BASE_BODY).id])
        self._passes = {g for g in range(model.ngeom) if _below(model, int(model.geom_bodyid[g]), base)}
        self._passes |= {model.geom(names.human_geom(region)).id for region in ("hand", "forearm")}

    # ----- the box -----

    def box_frame(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """B's origin and rotation in R."""
        return (self.data.site_xpos[self._box_site].copy(), self.data.site_xmat[self._box_site].reshape(3, 3).copy())

    def box_center(self) -> NDArray[np.float64]:
        """The box body's origin (its outer-bottom centre) in R."""
        return self.data.xpos[self._box_body].copy()

    def to_box(self, point) -> NDArray[np.float64]:
        origin, rotation = self.box_frame()
        return rotation.T @ (np.asarray(point) - origin)

    def from_box(self, xy, z: float = 0.0) -> NDArray[np.float64]:
        origin, rotation = self.box_frame()
        return origin + rotation @ np.array([xy[0], xy[1], z])

    def over_box_area(self, xy, margin_m: float) -> bool:
        """Whether ``xy`` (in R) is over the box's inner floor grown by ``margin_m``."""
        local = self.to_box([xy[0], xy[1], self.box_frame()[0][2]])
        return bool(-margin_m <= local[0] <= self.box.inner_length_m + margin_m
                    and -margin_m <= local[1] <= self.box.inner_width_m + margin_m)

    def box_edge_point(self, towards_xyz, offset_m: float) -> NDArray[np.float64]:
        """The point ``offset_m`` outside the box's outer edge on the line from its centre towards
        ``towards_xyz`` (the shoulder; xy in R)."""
        box = self.box
        origin, rotation = self.box_frame()
        center = origin + rotation @ np.array([box.inner_length_m / 2, box.inner_width_m / 2, 0.0])
        half = np.array([box.inner_length_m / 2 + box.wall_thickness_m, box.inner_width_m / 2 + box.wall_thickness_m])
        return queries.edge_point(center[:2], rotation[:2, :2], half, np.asarray(towards_xyz), offset_m)

    # ----- the items -----

    def item_position(self, name: str) -> NDArray[np.float64]:
        """The item's centre in R."""
        return self.data.xpos[self._item_body[name]].copy()

    def items_in_box(self, carrying: str | None) -> dict[str, NDArray[np.float64]]:
        """Items standing in the box (not the one he carries): their centres in B."""
        box = self.box
        origin, rotation = self.box_frame()
        local = (self.data.xpos[self._item_ids] - origin) @ rotation  # each row R^T (p - o)
        inside = ((local[:, 0] >= -IN_BOX_MARGIN_M) & (local[:, 0] <= box.inner_length_m + IN_BOX_MARGIN_M)
                  & (local[:, 1] >= -IN_BOX_MARGIN_M) & (local[:, 1] <= box.inner_width_m + IN_BOX_MARGIN_M)
                  & (local[:, 2] < self._max_height_m))
        return {name: local[k] for k in np.flatnonzero(inside) if (name := self.item_names[k]) != carrying}

    @property
    def inner(self) -> tuple[float, float]:
        """The box's inner floor, length and width [m]."""
        return self.box.inner_length_m, self.box.inner_width_m

    @property
    def diameter_m(self) -> float:
        """The diameter of his items [m] (cylinders: he places them by their round footprint)."""
        if self.kind.diameter_m is None:
            raise SimError(f"human: his items are {self.kind.shape}s, without a diameter")
        return self.kind.diameter_m

    def cells(self) -> tuple[int, int]:
        """Rows and columns of the box's item-sized cells."""
        return item_cells(*self.inner, self.diameter_m, self.config.perception.grid_resolution_m)

    def cell_center(self, cell: tuple[int, int]) -> NDArray[np.float64]:
        try:
            return queries.cell_center(cell, self.inner, self.cells())
        except ValueError as error:
            raise SimError(f"human: {error}") from None

    def clear_spot(self, spot, carrying: str | None) -> NDArray[np.float64] | None:
        return queries.clear_spot(spot, list(self.items_in_box(carrying).values()),
                                  diameter_m=self.diameter_m, inner_size_m=self.inner)

    def free_spot(self, carrying: str | None) -> NDArray[np.float64] | None:
        return queries.free_spot(list(self.items_in_box(carrying).values()), diameter_m=self.diameter_m,
                                 inner_size_m=self.inner, shape=self.cells())

    # ----- the robot -----

    def tcp(self) -> NDArray[np.float64]:
        """The robot's TCP in R (a view of the simulation's state: copy it to keep it)."""
        return self.data.site_xpos[self._tcp_site]

    def robot_body(self, name: str) -> NDArray[np.float64]:
        """The origin of the robot's body ``name`` in R."""
        if name not in self._robot_bodies:
            self._robot_bodies[name] = self._model.body(name).id
        return self.data.xpos[self._robot_bodies[name]].copy()

    def surface_under(self, points_xy: Sequence, from_z: float) -> tuple[float, str]:
        """The highest surface (bench, belt, box, items; not the robot, its item, nor the human) under any of
        ``points_xy`` (in R), looking straight down from ``from_z``: (its height in R [m], the geom's name)."""
        best, name = -np.inf, ""
        model, data = self._model, self.data
        geom = np.zeros(1, dtype=np.int32)
        down = np.array([0.0, 0.0, -1.0])
        held = self._robot_items()
        passes = self._passes | {g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in held}
        for x, y in points_xy:
            z = from_z
            while True:
                distance = mujoco.mj_ray(model, data, np.array([x, y, z]), down, None, 1, -1, geom)
                if distance < 0:
                    break
                if int(geom[0]) in passes:
                    z -= distance + _RAY_STEP_M
                    continue
                if z - distance > best:
                    best, name = z - distance, model.geom(int(geom[0])).name
                break
        if not np.isfinite(best):
            raise SimError(f"human: nothing to rest the hand on under {points_xy[0]}")
        return float(best), name

    def robot_working_near(self, xy, clearance_m: float) -> bool:
        """The robot's hand is over the box and within ``clearance_m`` of ``xy`` (in R), in xy."""
        tcp = self.tcp()[:2]
        return (self.over_box_area(tcp, margin_m=0.0)
                and float(np.linalg.norm(tcp - np.asarray(xy)[:2])) < clearance_m)


def _below(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    while body > 0:
        if body == ancestor:
            return True
        body = int(model.body_parentid[body])
    return False


__all__ = ["IN_BOX_MARGIN_M", "SceneView"]
