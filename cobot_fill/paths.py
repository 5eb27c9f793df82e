"""Where the robot model and the scenario files are, in a source checkout or an installed wheel."""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


def _first_existing(*candidates: Path) -> Path:
    for candidate in candidates:
        if candidate.exists():
            return candidate
    raise FileNotFoundError(f"none of these exist: {', '.join(str(c) for c in candidates)}")


def models_dir() -> Path:
    """The ``models/`` folder (repository root first, then the copy packed into a wheel)."""
    return _first_existing(_PACKAGE_DIR.parent / "models", _PACKAGE_DIR / "_assets" / "models")


def scenes_dir() -> Path:
    """The ``scenes/`` folder (repository root first, then the copy packed into a wheel)."""
    return _first_existing(_PACKAGE_DIR.parent / "scenes", _PACKAGE_DIR / "_assets" / "scenes")


def panda_model_path() -> Path:
    """``models/panda/panda.xml``: the one robot description MuJoCo and Pinocchio both load."""
    return models_dir() / "panda" / "panda.xml"
