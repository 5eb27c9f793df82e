"""The human's body: a hand and a forearm with mass that give way, as ISO/TS 15066's body model has them.

ISO/TS 15066:2016, Annex A models a body region struck by a robot as an effective mass behind a spring
(Table A.3) and limits the force it may feel (Table A.2; transient contact: twice the quasi-static value):

| region | effective mass | spring constant K | quasi-static limit | transient limit |
|---|---|---|---|---|
| hand and fingers | 0.6 kg | 75 N/mm | 140 N (palm) | 280 N |
| lower arm and wrist | 2 kg | 40 N/mm | 160 N | 320 N |

Each region is a free body with gravity compensation (the person holds his arm up) carrying a *skin*
body on three slide joints with the region's spring constant: the capsule the robot touches and the
camera sees is on the skin, so a contact compresses the tissue spring in series with the stiff contact.
The masses split 15 % to the skin and the rest to the body; the skin's damping ratio is 0.7.

The person moves a region by pulling it towards where he means it to be (the scripted pose): a
spring-damper at 8 Hz, critically damped, its force bounded by ``human.push_force_n`` (a person pushes
with tens of newtons, he does not impose a displacement), plus the weight of what he carries. The
forearm is pulled towards the pose that joins the hand where it *is* to the shoulder, so it follows a
hand that has been stopped.

:class:`ContactMeter` measures the robot-human contact force every tick, per region, in episodes: a
contact starts when the force rises above :data:`CONTACT_MIN_N` and ends when it has stayed below for
:data:`CONTACT_END_S`; its first :data:`TRANSIENT_S` are transient, the rest quasi-static.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

from cobot_fill.config.models import HumanConfig
from cobot_fill.jit import njit


@dataclass(frozen=True)
class BodyRegion:
    """One region of ISO/TS 15066's body model and the capsule that stands for it."""

    name: str
    mass_kg: float
    spring_n_per_m: float
    quasi_static_limit_n: float
    radius_m: float
    half_length_m: float

    @property
    def transient_limit_n(self) -> float:
        return 2.0 * self.quasi_static_limit_n


HAND = BodyRegion("hand", 0.6, 75_000.0, 140.0, 0.045, 0.05)
FOREARM = BodyRegion("forearm", 2.0, 40_000.0, 160.0, 0.04, 0.13)
REGIONS = (HAND, FOREARM)

#: Share of a region's effective mass on its skin body [-], and the skin's damping ratio [-].
SKIN_SHARE = 0.15
SKIN_DAMPING_RATIO = 0.7
#: Travel of the tissue spring before its stop [m] (a few centimetres of soft tissue).
SKIN_TRAVEL_M = 0.03
#: The person's servo: natural frequency [rad/s] and damping ratio, on the region's mass.
SERVO_OMEGA = 2 * math.pi * 8.0
SERVO_DAMPING_RATIO = 1.0
#: The servo's torque bound [N m].
SERVO_TORQUE_NM = 5.0

#: A contact starts above this force [N], ends once below it for this long [s]; its first TRANSIENT_S [s]
#: are transient (ISO/TS 15066: the first moments of an impact, before the body region is clamped or
#: pushed quasi-statically).
CONTACT_MIN_N = 1.0
CONTACT_END_S = 0.05
TRANSIENT_S = 0.5

#: The hand's capsule lies along its y axis (fingers ahead), its underside this far above the grip point.
HAND_GRIP_GAP_M = 0.005

GRAVITY = 9.81


def body_name(region: BodyRegion) -> str:
    return f"human_{region.name}"


def geom_name(region: BodyRegion) -> str:
    return f"human_{region.name}_geom"


def add_to_spec(spec: mujoco.MjSpec, human: HumanConfig, *, contype: int, conaffinity: int) -> None:
    """The hand and forearm (free bodies with their skins) at the rest pose."""
    world = spec.worldbody
    colours = {HAND.name: [0.85, 0.66, 0.52, 1.0], FOREARM.name: [0.3, 0.4, 0.7, 1.0]}
    for region in REGIONS:
        body = world.add_body(name=body_name(region), pos=list(human.rest_xyz_m))
        body.add_freejoint(name=f"{body_name(region)}_joint")
        body.gravcomp = 1.0
        body.sleep = mujoco.mjtSleepPolicy.mjSLEEP_NEVER
        if region is HAND:  # the capsule along the hand's y axis, its underside just above the grip point
            centre, quat = [0.0, 0.0, HAND.radius_m + HAND_GRIP_GAP_M], [math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0]
        else:
            centre, quat = [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]
        # The body's mass and the skin's sit at the capsule's centre, so the person's pull (applied at the
        # body's centre of mass) does not turn the region.
        body.explicitinertial = True
        body.mass = region.mass_kg * (1.0 - SKIN_SHARE)
        body.ipos = centre
        body.iquat = quat
        body.inertia = list(_capsule_inertia(region, body.mass))
        skin = body.add_body(name=f"{body_name(region)}_skin", pos=centre, quat=quat)
        skin.gravcomp = 1.0
        skin_mass = region.mass_kg * SKIN_SHARE
        damping = 2.0 * SKIN_DAMPING_RATIO * math.sqrt(region.spring_n_per_m * skin_mass)
        for axis, label in zip(np.eye(3), "xyz", strict=True):
            skin.add_joint(name=f"{body_name(region)}_skin_{label}", type=mujoco.mjtJoint.mjJNT_SLIDE,
                           axis=list(axis), stiffness=region.spring_n_per_m, damping=damping, limited=True,
                           range=[-SKIN_TRAVEL_M, SKIN_TRAVEL_M])
        skin.add_geom(name=geom_name(region), type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                      size=[region.radius_m, region.half_length_m, 0.0], mass=skin_mass,
                      rgba=colours[region.name], contype=contype, conaffinity=conaffinity,
                      # Stiff beside the tissue spring.
                      solref=[0.005, 1.0], solimp=[0.95, 0.99, 0.001, 0.5, 2.0])


def _capsule_inertia(region: BodyRegion, mass: float) -> tuple[float, float, float]:
    """Principal inertia of a solid cylinder of the capsule's size (about its centre, axis along z)."""
    r, h = region.radius_m, 2.0 * (region.half_length_m + region.radius_m)
    across = mass * (3 * r * r + h * h) / 12.0
    return across, across, 0.5 * mass * r * r


@dataclass
class ContactEpisode:
    """One contact between the robot and a body region: when [s], the peak transient (first
    :data:`TRANSIENT_S`) and quasi-static force [N], when it first crossed the reflex threshold
    (:class:`ContactMeter`), the robot bodies touched."""

    region: str
    start_s: float
    end_s: float | None = None
    peak_transient_n: float = 0.0
    peak_quasi_static_n: float = 0.0
    crossed_s: float | None = None
    peak_level: float = 0.0
    """The most the contact did to the robot against the reflex thresholds, as far as its joints felt it
    (:class:`ContactMeter`; 1: at them)."""
    robot_bodies: set[str] = field(default_factory=set)
    robot_activity: str = ""
    """What the robot was doing when the contact began (``CellRunner.activity``)."""
    action: str = ""
    """The human's action then."""

    def duration_s(self, now_s: float) -> float:
        return (self.end_s if self.end_s is not None else now_s) - self.start_s


class ContactMeter:
    """Robot-human contact forces every tick (``mj_contactForce``, normal and friction), per region.

    A contact *crosses the reflex threshold* when what it does to the robot passes the reflex's own
    thresholds: the joint torques it exerts (J^T f at the contact point, per joint against
    ``torque_thresholds_nm``), or, on the Franka Hand and its fingers, its force against
    ``force_threshold_n`` (the reflex's TCP force test) — both low-passed at ``filter_per_s`` as the reflex's
    momentum observer filters them (a one-tick spike of a chattering contact is not a push) — *and* the
    joints feel it: the torques of all the arm's contacts together (the human's, the held item's, the
    box's) pass the same test as the robot applies it (per joint, and the TCP force of a damped
    pseudo-inverse). A push near the base, where the joints feel little of it, may never cross; nor one
    the environment carries (the hand pressing the arm down onto the item it holds on the floor: the
    floor pushes back and the joints feel nothing). Its force is measured all the same."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, *, force_threshold_n: float,
                 torque_thresholds_nm, arm_dofs, filter_per_s: float, pinv_damping: float = 0.05) -> None:
        self.model = model
        self._filter = 1.0 - math.exp(-filter_per_s * float(model.opt.timestep))
        self.data = data
        self.force_threshold_n = force_threshold_n
        self._inverse_torque = 1.0 / np.asarray(torque_thresholds_nm, dtype=float)
        self._dofs = np.asarray(arm_dofs)
        hand = model.body("hand").id
        self._hand_bodies = {b for b in range(model.nbody) if _is_below(model, b, hand)}
        self._geoms = np.array([model.geom(geom_name(r)).id for r in REGIONS])
        self._is_human = np.zeros(model.ngeom, dtype=bool)  # a lookup per geom: np.isin sorts every tick
        self._is_human[self._geoms] = True
        link1 = model.body("link1").id
        self._arm_geom = np.array([_is_below(model, int(b), link1) for b in model.geom_bodyid])
        self._tcp_site = model.site("tcp").id
        self._lambda2_eye = pinv_damping ** 2 * np.eye(6)
        self._force = np.zeros(6)
        self._jacp = np.zeros((3, model.nv))
        self._jac_tcp = np.zeros((6, model.nv))
        self.reset()

    def reset(self) -> None:
        self.episodes: list[ContactEpisode] = []
        self.force_n = np.zeros(len(REGIONS))
        """Contact force on each region in the last step [N]."""
        self.peak_n = 0.0
        self.contact_ticks = 0
        self._open: list[ContactEpisode | None] = [None] * len(REGIONS)
        self._below_since = [0.0] * len(REGIONS)
        self._wrench = np.zeros((len(REGIONS), 3))
        self._torque = np.zeros((len(REGIONS), len(self._dofs)))
        self._felt = np.zeros(len(self._dofs))
        self._quiet = True  # no episode open and every low-passed value decayed to 0
        self._total_n = 0.0

    @property
    def total_n(self) -> float:
        """The contact force on all regions in the last step [N]."""
        return self._total_n

    @property
    def joint_torque_nm(self) -> NDArray[np.float64]:
        """The torque the human exerts on the arm's joints (J^T f of his contacts, all regions), low-passed as
        the reflex's observer sees it [N m]: what an ideal observer's tau_ext would read."""
        return self._torque.sum(axis=0)

    def measure(self) -> None:
        model, data = self.model, self.data
        if self._quiet and (data.ncon == 0 or not _any_listed(data.contact.geom, self._is_human)):
            self.force_n[:] = 0.0  # nobody touching and nothing to decay: the common tick, kept cheap
            return
        geoms = data.contact.geom
        human = self._is_human[geoms]
        touching = human.any(axis=1)
        force = np.zeros(len(REGIONS))
        hand_force = np.zeros((len(REGIONS), 3))
        torque = np.zeros((len(REGIONS), len(self._dofs)))
        felt = np.zeros(len(self._dofs))
        touched: list[set[str]] = [set() for _ in REGIONS]
        if touching.any():
            # Every contact of the arm with something else (the human, items, the box: what the joints feel)
            # and every contact of the human (his force, even on the base), each read once.
            arm = self._arm_geom[geoms]
            against_arm = arm[:, 0] != arm[:, 1]
            for i in np.flatnonzero(against_arm | touching):
                pair = geoms[i]
                mujoco.mj_contactForce(model, data, int(i), self._force)
                # The contact frame's normal points from geom1 to geom2 and the force acts on geom2 along
                # it; MuJoCo orders a pair by geom type, so the robot is geom1 of some pairs, geom2 of others.
                robot_second = bool(human[i, 0]) if touching[i] else bool(arm[i, 1])
                contact = data.contact[int(i)]
                world_force = contact.frame.reshape(3, 3).T @ self._force[:3]
                if not robot_second:
                    world_force = -world_force  # the force on the robot
                robot_body = int(model.geom_bodyid[pair[1] if robot_second else pair[0]])
                mujoco.mj_jac(model, data, self._jacp, None, contact.pos, robot_body)
                joint_torque = self._jacp[:, self._dofs].T @ world_force
                if against_arm[i]:
                    felt += joint_torque
                if not touching[i]:
                    continue
                k = int(np.flatnonzero(self._geoms == (pair[0] if human[i, 0] else pair[1]))[0])
                force[k] += float(np.linalg.norm(self._force[:3]))
                touched[k].add(model.body(robot_body).name)
                torque[k] += joint_torque
                if robot_body in self._hand_bodies:
                    hand_force[k] += world_force
        # What the robot's joints and hand feel, low-passed as the reflex's own observer sees it (first
        # order at its gain): the crossing is when an ideal observer would pass the thresholds.
        self._torque += self._filter * (torque - self._torque)
        self._wrench += self._filter * (hand_force - self._wrench)
        self._felt += self._filter * (felt - self._felt)
        self._torque[np.abs(self._torque) < 1e-6] = 0.0
        self._wrench[np.abs(self._wrench) < 1e-6] = 0.0
        self._felt[np.abs(self._felt) < 1e-6] = 0.0
        level = np.maximum(np.abs(self._torque * self._inverse_torque).max(axis=1),
                           np.linalg.norm(self._wrench, axis=1) / self.force_threshold_n)
        level = np.minimum(level, self._felt_level())
        self.force_n = force
        self._total_n = float(force.sum())
        if force.any():
            self.contact_ticks += 1
            self.peak_n = max(self.peak_n, float(force.sum()))
        now = float(data.time)
        for k, region in enumerate(REGIONS):
            episode = self._open[k]
            if force[k] >= CONTACT_MIN_N:
                if episode is None:
                    episode = self._open[k] = ContactEpisode(region.name, now)
                    self.episodes.append(episode)
                self._below_since[k] = now
            if episode is None:
                continue
            if now - episode.start_s < TRANSIENT_S:
                episode.peak_transient_n = max(episode.peak_transient_n, float(force[k]))
            else:
                episode.peak_quasi_static_n = max(episode.peak_quasi_static_n, float(force[k]))
            episode.robot_bodies |= touched[k]
            episode.peak_level = max(episode.peak_level, float(level[k]))
            if episode.crossed_s is None and level[k] >= 1.0:
                episode.crossed_s = now
            if force[k] < CONTACT_MIN_N and now - self._below_since[k] >= CONTACT_END_S:
                episode.end_s = self._below_since[k]
                self._open[k] = None
        self._quiet = (not any(self._open) and not self._torque.any() and not self._wrench.any()
                       and not self._felt.any())


    def _felt_level(self) -> float:
        """The reflex's plain test on the low-passed torques of all the arm's contacts: per joint against the
        thresholds, and the TCP force a damped pseudo-inverse makes of them against ``force_threshold_n``."""
        felt = self._felt
        if not felt.any():
            return 0.0
        mujoco.mj_jacSite(self.model, self.data, self._jac_tcp[:3], self._jac_tcp[3:], self._tcp_site)
        jacobian = self._jac_tcp[:, self._dofs]
        wrench = np.linalg.solve(jacobian @ jacobian.T + self._lambda2_eye, jacobian @ felt)
        return max(float(np.abs(felt * self._inverse_torque).max()),
                   float(np.linalg.norm(wrench[:3])) / self.force_threshold_n)


@njit
def _any_listed(pairs, listed):
    """Whether any geom of the contact pairs (ncon x 2) is ``listed`` (a lookup per geom)."""
    for i in range(pairs.shape[0]):
        if listed[pairs[i, 0]] or listed[pairs[i, 1]]:
            return True
    return False


def _is_below(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    while body > 0:
        if body == ancestor:
            return True
        body = int(model.body_parentid[body])
    return False


@njit
def _servo_wrench(qpos, qvel, q, v, reference, previous, reference_quat, mass, inertia, push_force_n, load_kg, dt,
                  out):
    """The servo's wrench on a free body (position at ``qpos[q:q+3]``, quaternion after it; velocity at
    ``qvel[v:v+6]``, angular in the body's frame) into ``out`` (6: force, torque in the world frame): a
    spring-damper towards the reference pose, the pull bounded by ``push_force_n`` and the torque by
    SERVO_TORQUE_NM, the load's weight carried. Compiled: as NumPy and mju_* calls it cost 8 us a region
    and tick. The quaternion algebra is MuJoCo's (mju_negQuat, mju_mulQuat, mju_quat2Vel, mju_quat2Mat)."""
    stiffness = mass * SERVO_OMEGA * SERVO_OMEGA
    damping = 2.0 * SERVO_DAMPING_RATIO * SERVO_OMEGA * mass
    pull = np.empty(3)
    for i in range(3):
        pull[i] = (stiffness * (reference[i] - qpos[q + i])
                   + damping * ((reference[i] - previous[i]) / dt - qvel[v + i]))
    norm = math.sqrt(pull[0] * pull[0] + pull[1] * pull[1] + pull[2] * pull[2])
    if norm > push_force_n:
        scale = push_force_n / norm
        for i in range(3):
            pull[i] *= scale
    pull[2] += load_kg * GRAVITY
    # Orientation: the error quaternion reference * conj(quat) as a rotation vector.
    w, x, y, z = qpos[q + 3], qpos[q + 4], qpos[q + 5], qpos[q + 6]
    a0, a1, a2, a3 = reference_quat[0], reference_quat[1], reference_quat[2], reference_quat[3]
    b0, b1, b2, b3 = w, -x, -y, -z
    e0 = a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3
    e1 = a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2
    e2 = a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1
    e3 = a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0
    sin_half = math.sqrt(e1 * e1 + e2 * e2 + e3 * e3)
    if sin_half < 1e-15:
        e1, e2, e3 = 1.0, 0.0, 0.0
    else:
        e1, e2, e3 = e1 / sin_half, e2 / sin_half, e3 / sin_half
    angle = 2.0 * math.atan2(sin_half, e0)
    if angle > math.pi:
        angle -= 2.0 * math.pi
    rotvec = (e1 * angle, e2 * angle, e3 * angle)
    # Angular velocity in the world frame: R(quat) omega_body.
    if w == 1.0 and x == 0.0 and y == 0.0 and z == 0.0:
        r = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    else:
        q00, q01, q02, q03 = w * w, w * x, w * y, w * z
        q11, q12, q13, q22, q23, q33 = x * x, x * y, x * z, y * y, y * z, z * z
        r = (q00 + q11 - q22 - q33, 2 * (q12 - q03), 2 * (q13 + q02),
             2 * (q12 + q03), q00 - q11 + q22 - q33, 2 * (q23 - q01),
             2 * (q13 - q02), 2 * (q23 + q01), q00 - q11 - q22 + q33)
    torque = np.empty(3)
    for i in range(3):
        omega = r[3 * i] * qvel[v + 3] + r[3 * i + 1] * qvel[v + 4] + r[3 * i + 2] * qvel[v + 5]
        torque[i] = inertia * (SERVO_OMEGA * SERVO_OMEGA * rotvec[i] - 2.0 * SERVO_DAMPING_RATIO * SERVO_OMEGA * omega)
    tnorm = math.sqrt(torque[0] * torque[0] + torque[1] * torque[1] + torque[2] * torque[2])
    if tnorm > SERVO_TORQUE_NM:
        scale = SERVO_TORQUE_NM / tnorm
        for i in range(3):
            torque[i] *= scale
    for i in range(3):
        out[i] = pull[i]
        out[3 + i] = torque[i]


class _Servo:
    """The person's pull on one region towards its reference pose (see the module docstring)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, region: BodyRegion, push_force_n: float) -> None:
        self.data = data
        self.region = region
        self.body = model.body(body_name(region)).id
        joint = model.body(body_name(region)).jntadr[0]
        self.qpos = int(model.jnt_qposadr[joint])
        self.qvel = int(model.jnt_dofadr[joint])
        self.mass = region.mass_kg
        self.inertia = float(max(_capsule_inertia(region, region.mass_kg)))
        self.push_force_n = push_force_n
        self.load_kg = 0.0
        self.load_inertia = 0.0
        self.reference = np.zeros(3)
        self.reference_quat = np.array([1.0, 0.0, 0.0, 0.0])
        self._previous = None
        # Views made once (MjData's arrays keep their memory for the data's life): used every tick.
        self._data_qpos, self._data_qvel = data.qpos, data.qvel
        self._position_view = data.qpos[self.qpos:self.qpos + 3]
        self._wrench_view = data.xfrc_applied[self.body]

    @property
    def position(self) -> NDArray[np.float64]:
        return self._position_view.copy()

    @property
    def quat(self) -> NDArray[np.float64]:
        return self.data.qpos[self.qpos + 3:self.qpos + 7].copy()

    def place(self, position, quat) -> None:
        """Put the region at a pose, at rest, with the reference there (reset)."""
        self.data.qpos[self.qpos:self.qpos + 3] = position
        self.data.qpos[self.qpos + 3:self.qpos + 7] = quat
        self.data.qvel[self.qvel:self.qvel + 6] = 0.0
        self.reference = np.asarray(position, dtype=float).copy()
        self.reference_quat = np.asarray(quat, dtype=float).copy()
        self._previous = None

    def apply(self, dt: float) -> None:
        previous = self.reference if self._previous is None else self._previous
        _servo_wrench(self._data_qpos, self._data_qvel, self.qpos, self.qvel, self.reference, previous,
                      self.reference_quat, self.mass + self.load_kg, self.inertia + self.load_inertia,
                      self.push_force_n, self.load_kg, dt, self._wrench_view)
        self._previous = self.reference.copy()


class HumanBody:
    """The hand and the forearm, pulled towards their reference poses every tick (:meth:`apply`)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, human: HumanConfig) -> None:
        self.model = model
        self.data = data
        self.hand = _Servo(model, data, HAND, human.push_force_n)
        self.forearm = _Servo(model, data, FOREARM, human.push_force_n)

    def carry(self, body_id: int | None) -> None:
        """The hand holds ``body_id`` (None: nothing): its weight joins the hand's pull, its inertia the
        hand's servo."""
        if body_id is None:
            self.hand.load_kg = self.hand.load_inertia = 0.0
            return
        self.hand.load_kg = float(self.model.body_subtreemass[body_id])
        offset = self.data.xipos[body_id] - self.hand.position
        self.hand.load_inertia = float(self.model.body_inertia[body_id].max() + self.hand.load_kg * offset @ offset)

    def apply(self, dt: float) -> None:
        self.hand.apply(dt)
        self.forearm.apply(dt)

    def pressed_direction(self) -> NDArray[np.float64] | None:
        """The unit direction (in R) the robot presses the hand's or forearm's skin in, whichever is pressed
        more; None when neither is pressed by 0.2 mm."""
        best, direction = 2e-4, None
        for servo in (self.hand, self.forearm):
            skin = self.model.body(f"{body_name(servo.region)}_skin").id
            joint = int(self.model.body_jntadr[skin])
            offset = self.data.qpos[self.model.jnt_qposadr[joint]:self.model.jnt_qposadr[joint] + 3]
            rotation = self.data.xmat[skin].reshape(3, 3)
            displacement = rotation @ offset
            norm = float(np.linalg.norm(displacement))
            if norm > best:
                best, direction = norm, displacement / norm
        return direction


__all__ = ["FOREARM", "HAND", "REGIONS", "BodyRegion", "ContactEpisode", "ContactMeter", "HumanBody", "add_to_spec"]
