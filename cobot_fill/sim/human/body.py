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
The masses split :data:`SKIN_SHARE` to the skin and the rest to the body; the skin's damping ratio is
:data:`SKIN_DAMPING_RATIO`. The scene builds them (``sim/scene.py``), the person moves them
(:mod:`.hand`), the contact meter measures what they feel (:mod:`cobot_fill.sim.contact_meter`).

Pure numbers: the body model, no MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass

from cobot_fill import iso_ts_15066 as iso
from cobot_fill.iso_ts_15066 import TRANSIENT_FACTOR
from cobot_fill.sim import names
from cobot_fill.sim.contact_meter import ContactEpisode  # re-exported: tests/test_safety.py imports it from here


@dataclass(frozen=True)
class BodyRegion(iso.Region):
    """One region of ISO/TS 15066's body model (:class:`cobot_fill.iso_ts_15066.Region`: its mass, spring and
    limits) and the capsule that stands for it [m]."""

    radius_m: float
    half_length_m: float

    @classmethod
    def of(cls, region: iso.Region, radius_m: float, half_length_m: float) -> BodyRegion:
        return cls(region.name, region.mass_kg, region.spring_n_per_m, region.quasi_static_limit_n, radius_m,
                   half_length_m)


HAND = BodyRegion.of(iso.HAND, 0.045, 0.05)
FOREARM = BodyRegion.of(iso.LOWER_ARM, 0.04, 0.13)
REGIONS = (HAND, FOREARM)

#: Share of a region's effective mass on its skin body [-], and the skin's damping ratio [-].
SKIN_SHARE = 0.15
SKIN_DAMPING_RATIO = 0.7
#: Travel of the tissue spring before its stop [m] (a few centimetres of soft tissue).
SKIN_TRAVEL_M = 0.03

#: The hand's capsule lies along its y axis (fingers ahead), its underside this far above the grip point [m].
HAND_GRIP_GAP_M = 0.005


def body_name(region: BodyRegion) -> str:
    """The region's free body in the model."""
    return names.human_body(region.name)


def geom_name(region: BodyRegion) -> str:
    """The region's capsule in the model."""
    return names.human_geom(region.name)


def capsule_inertia(region: BodyRegion, mass: float) -> tuple[float, float, float]:
    """Principal inertia [kg m^2] of a solid cylinder of the capsule's size and ``mass`` [kg] (about its
    centre, axis along z): the region's body in the model, and the servo's bound on turning it."""
    r, h = region.radius_m, 2.0 * (region.half_length_m + region.radius_m)
    across = mass * (3 * r * r + h * h) / 12.0
    return across, across, 0.5 * mass * r * r


__all__ = ["FOREARM", "HAND", "HAND_GRIP_GAP_M", "REGIONS", "SKIN_DAMPING_RATIO", "SKIN_SHARE", "SKIN_TRAVEL_M",
           "TRANSIENT_FACTOR", "BodyRegion", "ContactEpisode", "body_name", "capsule_inertia", "geom_name"]
