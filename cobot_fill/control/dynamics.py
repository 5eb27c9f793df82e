"""Rigid-body dynamics of the Panda from Pinocchio, loaded from ``models/panda/panda.xml``.

The same MJCF file is what MuJoCo simulates, so there is one robot description; the joint armature and
damping written there reach both (``tests/test_model_consistency.py``). The hand's two finger joints are
in the Pinocchio model too; the controller sees the 7 arm joints and treats the fingers as locked at the
last width it was told (:meth:`PandaDynamics.set_finger_width`): the arm block of the full mass matrix is
exactly the mass matrix of that locked system.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from cobot_fill import franka
from cobot_fill.paths import panda_model_path

N = franka.N_JOINTS


class PandaDynamics:
    """M(q), C(q, dq) dq, g(q), C(q, dq), the TCP pose and the TCP Jacobian of the Panda arm.

    Call :meth:`update` once per control tick with the measured state; after it returns, every property
    below refers to that state. Frames and units: positions in R [m], rotations as 3x3 matrices of the
    TCP frame in R, the Jacobian maps dq [rad/s] to the TCP twist (v [m/s], w [rad/s]) in R's axes
    (Pinocchio's LOCAL_WORLD_ALIGNED), torques in N m.
    """

    def __init__(self, model_path: str | Path | None = None, *, tcp_frame: str = "tcp",
                 finger_width_m: float = franka.HAND_MAX_WIDTH) -> None:
        path = Path(model_path) if model_path is not None else panda_model_path()
        self.model = pin.buildModelFromMJCF(str(path))
        if self.model.nv != N + 2:
            raise ValueError(f"{path}: expected 7 arm joints and 2 finger joints, got nv = {self.model.nv}")
        self.data = self.model.createData()
        if not self.model.existFrame(tcp_frame):
            raise ValueError(f"{path}: no frame (site) named {tcp_frame!r}")
        self.tcp_frame_id = self.model.getFrameId(tcp_frame)
        self.joint_damping = np.array(self.model.damping[:N])
        self._q = np.zeros(self.model.nq)
        self._v = np.zeros(self.model.nv)
        self.set_finger_width(finger_width_m)
        self._coriolis_valid = False
        self._kinematics_data = self.model.createData()
        self._v_other = np.zeros(self.model.nv)
        self._zero_v = np.zeros(self.model.nv)
        # The arm's blocks of Pinocchio's data, as views: the algorithms below write into the same memory.
        data = self.data
        self._mass_matrix = data.M[:N, :N]
        self._nle = data.nle[:N]
        self._gravity = data.g[:N]
        self._coriolis = data.C[:N, :N]

    def set_finger_width(self, width_m: float) -> None:
        """Lock the fingers at an opening of ``width_m`` [m] (each finger at half of it)."""
        if not 0.0 <= width_m <= franka.HAND_MAX_WIDTH + 1e-9:
            raise ValueError(f"finger width {width_m} m is outside [0, {franka.HAND_MAX_WIDTH}]")
        self._q[N:] = 0.5 * width_m

    @property
    def moving_mass_kg(self) -> float:
        """The mass of every body the arm's joints move (links 1-7, the hand, the fingers) [kg]."""
        return float(sum(self.model.inertias[i].mass for i in range(1, self.model.njoints)))

    @property
    def finger_q(self) -> NDArray[np.float64]:
        """The two finger joints where the fingers are locked [m] (a copy)."""
        return self._q[N:].copy()

    @property
    def arm_q(self) -> NDArray[np.float64]:
        """The arm's joints of the last :meth:`update` [rad] (a copy)."""
        return self._q[:N].copy()

    def update(self, q: NDArray[np.float64], dq: NDArray[np.float64], *, coriolis_matrix: bool = False) -> None:
        """Compute all terms at the state (q [rad], dq [rad/s]) of the 7 arm joints.

        ``coriolis_matrix=True`` also computes C(q, dq) (needed by the momentum observer).
        """
        self._q[:N] = q
        self._v[:N] = dq
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, self._q, self._v)
        pose = pin.updateFramePlacement(model, data, self.tcp_frame_id)
        self._tcp_position = pose.translation
        self._tcp_rotation = pose.rotation
        self._jacobian = pin.getFrameJacobian(model, data, self.tcp_frame_id, pin.LOCAL_WORLD_ALIGNED)[:, :N]
        self._coriolis_valid = coriolis_matrix
        if coriolis_matrix:
            pin.computeCoriolisMatrix(model, data, self._q, self._v)  # into data.C

    def jdot_dq(self, dq: NDArray[np.float64]) -> NDArray[np.float64]:
        """dJ/dt dq at the joints of the last :meth:`update`, moving at ``dq`` (7): the TCP's classical
        acceleration with no joint acceleration (6: linear, angular in R's axes) [m/s^2, rad/s^2]. On a data
        of its own: the tick's terms are kept."""
        model, data = self.model, self._kinematics_data
        self._v_other[:N] = dq
        pin.forwardKinematics(model, data, self._q, self._v_other, self._zero_v)
        return pin.getFrameClassicalAcceleration(model, data, self.tcp_frame_id, pin.LOCAL_WORLD_ALIGNED).vector

    def skeleton(self, *, below_tcp_m: float = 0.07) -> NDArray[np.float64]:
        """Points along the arm in R (10 x 3) [m]: the base, the joint origins of joints 1-7, the TCP, and a
        point ``below_tcp_m`` further along the TCP's z (a held item); segments between consecutive points
        with a radius bound the robot (valid after :meth:`update`)."""
        points = [np.zeros(3)] + [self.data.oMi[j].translation for j in range(1, N + 1)]
        points.append(self._tcp_position)
        points.append(self._tcp_position + self._tcp_rotation[:, 2] * below_tcp_m)
        return np.array(points)

    @property
    def mass_matrix(self) -> NDArray[np.float64]:
        """M(q) of the arm (7x7) [kg m^2], armature included."""
        return self._mass_matrix

    @property
    def nonlinear_effects(self) -> NDArray[np.float64]:
        """C(q, dq) dq + g(q) [N m]."""
        return self._nle

    @property
    def gravity(self) -> NDArray[np.float64]:
        """g(q) [N m]."""
        return self._gravity

    @property
    def coriolis_matrix(self) -> NDArray[np.float64]:
        """C(q, dq) (7x7), with dM/dt = C + C^T. Valid only after ``update(..., coriolis_matrix=True)``."""
        if not self._coriolis_valid:
            raise RuntimeError("coriolis_matrix needs update(q, dq, coriolis_matrix=True)")
        return self._coriolis

    @property
    def tcp_position(self) -> NDArray[np.float64]:
        """TCP position in R [m]."""
        return self._tcp_position

    @property
    def tcp_rotation(self) -> NDArray[np.float64]:
        """Rotation of the TCP frame in R (3x3)."""
        return self._tcp_rotation

    @property
    def tcp_jacobian(self) -> NDArray[np.float64]:
        """TCP Jacobian (6x7): rows 0-2 linear velocity, rows 3-5 angular velocity, in R's axes."""
        return self._jacobian

    def tcp_pose_at(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(position, rotation) of the TCP at configuration q, without touching the tick's state."""
        data = self.model.createData()
        qq = self._q.copy()
        qq[:N] = q
        pin.framesForwardKinematics(self.model, data, qq)
        pose = data.oMf[self.tcp_frame_id]
        return pose.translation.copy(), pose.rotation.copy()
