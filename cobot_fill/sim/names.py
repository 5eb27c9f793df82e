"""The names the cell's MuJoCo model gives its bodies, sites, geoms and constraints, in one place: the scene
(:mod:`cobot_fill.sim.scene`) names them so, and the rest of the simulator (the camera, the conveyor, the
human, the contact meter) finds them by these names. Plain strings, no MuJoCo: importing it builds nothing.
"""

from __future__ import annotations

#: The top-down RGB-D camera.
CAMERA_NAME = "top_camera"
#: The safety camera over the whole cell (speed and separation monitoring).
SAFETY_CAMERA_NAME = "safety_camera"
#: The box's body (at its outer-bottom centre) and the site B (its inner floor corner, x along the long side).
BOX_BODY = "box"
BOX_FRAME_SITE = "box_frame"
#: The conveyor's body, its pick station's site on the belt and the ArUco marker's geom.
CONVEYOR_BODY = "conveyor"
PICK_SITE = "pick_station"
MARKER_GEOM = "aruco_marker"

#: The robot (``models/panda/panda.xml``): its TCP site, the Franka Hand's body (the fingers are below it) and
#: the arm's first link (the arm's bodies are it and those below it).
TCP_SITE = "tcp"
ROBOT_HAND_BODY = "hand"
ARM_BASE_BODY = "link1"


def arm_joint(k: int) -> str:
    """The arm's joint ``k`` (1 to 7)."""
    return f"joint{k}"


#: The scripted human's regions: a free body each, carrying a skin body with the capsule the robot touches.
HUMAN_HAND = "human_hand"
HUMAN_FOREARM = "human_forearm"
CARRY_WELD_PREFIX = "human_carry_"
"""Weld constraints hand -> item k (``human_carry_item_k``) and hand -> box (``human_carry_box``),
inactive until the human takes hold."""


def human_body(region: str) -> str:
    """The free body of the human's region ``region`` (``"hand"``, ``"forearm"``)."""
    return f"human_{region}"


def human_skin(region: str) -> str:
    """The region's skin body (on three slide joints, the tissue spring)."""
    return f"{human_body(region)}_skin"


def human_geom(region: str) -> str:
    """The region's capsule (on its skin): what the robot touches and the camera sees."""
    return f"{human_body(region)}_geom"


def carry_weld(body: str) -> str:
    """The weld constraint with which the human's hand holds ``body`` (an item, the box)."""
    return f"{CARRY_WELD_PREFIX}{body}"


__all__ = ["ARM_BASE_BODY", "BOX_BODY", "BOX_FRAME_SITE", "CAMERA_NAME", "CARRY_WELD_PREFIX", "CONVEYOR_BODY",
           "HUMAN_FOREARM", "HUMAN_HAND", "MARKER_GEOM", "PICK_SITE", "ROBOT_HAND_BODY", "SAFETY_CAMERA_NAME",
           "TCP_SITE", "arm_joint", "carry_weld", "human_body", "human_geom", "human_skin"]
