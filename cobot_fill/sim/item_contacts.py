"""What the held item does to the box: the contact force between the item in the Franka Hand's fingers and
the box (its floor and walls) and the other items, from MuJoCo's contacts (``mj_contactForce``, normal and
friction). Ground truth, for the report's judges only: the robot
knows the same force only through its observer's estimate of F_ext.

The *held item* of a tick is the item a geom of the Franka Hand or its fingers touches (none: nothing
held). Its *contact force* is the norm of the vector sum of the forces on it from its contacts with
anything but the robot: the net force the environment puts on it, the quantity the observer's F_ext
estimates at the TCP (there less the item's weight, which the controller's model carries). A human's
hand is not counted here: the safety judge has his contacts.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from cobot_fill.jit import njit
from cobot_fill.sim import names
from cobot_fill.sim.contact_meter import is_below


class HeldItemContacts:
    """The held item's contact force of the last step (the module docstring); cheap when nothing is held."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, item_bodies: Sequence[str], *,
                 box_body: str = names.BOX_BODY) -> None:
        self.model, self.data = model, data
        item_ids = np.array([model.body(name).id for name in item_bodies], dtype=int)
        self._item_of_geom = np.full(model.ngeom, -1, dtype=int)  # the item body of each geom (-1: none)
        for body in item_ids:
            self._item_of_geom[model.geom_bodyid == body] = body
        hand = model.body(names.ROBOT_HAND_BODY).id
        self._is_hand = np.array([is_below(model, int(b), hand) for b in model.geom_bodyid])
        box = model.body(box_body).id
        self._is_box_or_item = (self._item_of_geom >= 0) | np.array([is_below(model, int(b), box)
                                                                     for b in model.geom_bodyid])
        left, right = model.body("left_finger").id, model.body("right_finger").id
        self._finger_of_geom = np.zeros(model.ngeom, dtype=np.int8)  # 1: the left finger's, 2: the right's
        self._finger_of_geom[[is_below(model, int(b), left) for b in model.geom_bodyid]] = 1
        self._finger_of_geom[[is_below(model, int(b), right) for b in model.geom_bodyid]] = 2
        self._force = np.zeros(6)
        self._elliptic = model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC

    def held_item(self) -> int:
        """The body id of the item a geom of the hand or its fingers touches (-1: none)."""
        if self.data.ncon == 0:
            return -1
        return int(_held(self.data.contact.geom, self._item_of_geom, self._is_hand))

    def pinched_item(self) -> int:
        """The body id of the item both fingers touch (-1: none): the item in the hand's grasp, not one its
        fingertips brush in passing."""
        ncon = self.data.ncon
        if ncon == 0:
            return -1
        geoms = self.data.contact.geom[:ncon]
        items = self._item_of_geom[geoms]
        fingers = self._finger_of_geom[geoms[:, ::-1]]  # the finger (if any) each item geom meets
        touched = (items >= 0) & (fingers > 0)
        if not touched.any():
            return -1
        for body in np.unique(items[touched]):
            sides = fingers[touched & (items == body)]
            if (sides == 1).any() and (sides == 2).any():
                return int(body)
        return -1

    def force_n(self) -> float:
        """The held item's contact force now [N] (0: nothing held)."""
        force = self.held_force_n()
        return 0.0 if force is None else force

    def held_force_n(self) -> float | None:
        """The held item's contact force now [N]; None when nothing is held (one scan for both)."""
        if self.data.ncon == 0:
            return None
        geoms = self.data.contact.geom
        body = int(_held(geoms, self._item_of_geom, self._is_hand))
        return None if body < 0 else float(np.linalg.norm(self._sum(geoms, body)))

    def force_on(self, body: int) -> np.ndarray:
        """The vector sum of the contact forces on item ``body`` (its id) from the box and the other items, in
        the world frame [N]."""
        return self._sum(self.data.contact.geom, body) if self.data.ncon else np.zeros(3)

    def _sum(self, geoms: np.ndarray, body: int) -> np.ndarray:
        model, data = self.model, self.data
        total = np.zeros(3)
        if self._elliptic:  # the contact's force is its efc_force, in the contact frame (mj_contactForce)
            contact = data.contact
            _net_force(geoms, self._item_of_geom, self._is_box_or_item, body, contact.frame, contact.efc_address,
                       contact.dim, data.efc_force, total)
            return total
        sides = _sides(geoms, self._item_of_geom, self._is_box_or_item, body)  # +1: the item is geom2, -1: geom1
        for i in np.flatnonzero(sides):
            mujoco.mj_contactForce(model, data, int(i), self._force)
            world_force = data.contact.frame[i].reshape(3, 3).T @ self._force[:3]  # on geom2, along 1 -> 2
            total += sides[i] * world_force
        return total


@njit
def _held(geoms, item_of_geom, is_hand):
    """The item body a hand geom touches in the contact pairs ``geoms`` (n x 2), -1: none."""
    for i in range(geoms.shape[0]):
        a, b = geoms[i, 0], geoms[i, 1]
        if is_hand[a] and item_of_geom[b] >= 0:
            return item_of_geom[b]
        if is_hand[b] and item_of_geom[a] >= 0:
            return item_of_geom[a]
    return -1


@njit
def _side(a, b, item_of_geom, is_box_or_item, body):
    """For the contact pair of geoms (a, b): +1 where ``body`` is geom2 against the box or another item, -1
    where it is geom1, 0 otherwise (a self-contact too)."""
    first, second = item_of_geom[a] == body, item_of_geom[b] == body
    if second and not first and is_box_or_item[a]:
        return 1.0
    if first and not second and is_box_or_item[b]:
        return -1.0
    return 0.0


@njit
def _sides(geoms, item_of_geom, is_box_or_item, body):
    """:func:`_side` of each contact pair in ``geoms`` (n x 2)."""
    n = geoms.shape[0]
    out = np.zeros(n, dtype=np.float64)
    for i in range(n):
        out[i] = _side(geoms[i, 0], geoms[i, 1], item_of_geom, is_box_or_item, body)
    return out


@njit
def _net_force(geoms, item_of_geom, is_box_or_item, body, frames, efc_address, dims, efc_force, out):
    """The sum into ``out`` (3, world frame) of the forces on ``body`` from the box and the other items, for
    an elliptic cone: each contact's force is its first min(dim, 3) constraint forces in its frame (normal,
    two tangents; the rows of ``frames``), as ``mj_contactForce`` has it; a contact with no constraint
    (efc_address < 0) adds none. The sides as :func:`_side`."""
    for i in range(geoms.shape[0]):
        side = _side(geoms[i, 0], geoms[i, 1], item_of_geom, is_box_or_item, body)
        address = efc_address[i]
        if side == 0.0 or address < 0:
            continue
        for k in range(min(dims[i], 3)):
            f = side * efc_force[address + k]
            for r in range(3):
                out[r] += frames[i, 3 * k + r] * f


__all__ = ["HeldItemContacts"]
