"""The ArUco marker texture of the conveyor's pick station, drawn with ``cv2.aruco`` at build time."""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray


def marker_texture(dictionary: str, marker_id: int, *, pixels_per_cell: int = 16,
                   quiet_zone_cells: int = 1) -> NDArray[np.uint8]:
    """RGB image (H, W, 3) of the marker with a white quiet zone of ``quiet_zone_cells`` cells around it.

    The black square (marker cells + its 1-cell black border) spans the central
    ``(n + 2) * pixels_per_cell`` pixels, where n is the dictionary's marker size in cells.
    """
    aruco_dict = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    cells = aruco_dict.markerSize + 2
    if not 0 <= marker_id < aruco_dict.bytesList.shape[0]:
        raise ValueError(f"marker id {marker_id} is not in {dictionary}")
    image = cv2.aruco.generateImageMarker(aruco_dict, marker_id, cells * pixels_per_cell, borderBits=1)
    pad = quiet_zone_cells * pixels_per_cell
    image = cv2.copyMakeBorder(image, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)
    return np.ascontiguousarray(np.repeat(image[:, :, None], 3, axis=2))


def quiet_zone_scale(dictionary: str, quiet_zone_cells: int = 1) -> float:
    """Ratio of the whole texture's side to the black square's side."""
    aruco_dict = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    cells = aruco_dict.markerSize + 2
    return (cells + 2 * quiet_zone_cells) / cells
