"""Bundled presets: one scene JSON each in the top-level ``presets/`` folder."""

from __future__ import annotations

from pathlib import Path

from .errors import SceneError
from .files import is_regular
from .jsonio import load_json
from .resources import PRESETS_DIR

#: The look the studio and the CLI open on.
DEFAULT_PRESET = "crystal-sphere"


def list_presets() -> list[str]:
    """Names of the bundled presets, sorted."""
    return sorted(p.stem for p in PRESETS_DIR.glob("*.json"))


def preset_path(name: str) -> Path:
    """The JSON file of preset ``name``.

    Raises
    ------
    SceneError
        For an unknown name; the message lists the known ones.
    """
    p = PRESETS_DIR / f"{name}.json"
    if not is_regular(p):
        raise SceneError(
            f"unknown preset; expected one of {', '.join(list_presets())}", source=name
        )
    return p


def preset_description(name: str) -> str:
    """The preset's one-line ``description`` (empty if none)."""
    try:
        data = load_json(preset_path(name), error=SceneError, what="preset")
    except SceneError:
        return ""
    return str(data.get("description", "")) if isinstance(data, dict) else ""
