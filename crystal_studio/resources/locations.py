"""The folders resources are looked up in, and where downloads are cached.

Environment variables override every folder (tests and portable installs use them):

``CRYSTAL_STUDIO_RESOURCES``  bundled data (default: ``resources/`` in the checkout)
``CRYSTAL_STUDIO_PRESETS``    bundled presets (default: ``presets/``)
``CRYSTAL_STUDIO_DATA``       the user's data folder (default: the platform's user data
                              folder, e.g. ``~/.local/share/crystal-studio``)
``CRYSTAL_STUDIO_CACHE``      the download cache (default: the platform's user cache
                              folder + ``/downloads``, e.g. ``~/.cache/crystal-studio/downloads``)
"""

from __future__ import annotations

import os
from pathlib import Path

import platformdirs

APP_NAME = "crystal-studio"

#: The repository root (this package is installed editable, beside the data folders).
PROJECT_ROOT = Path(__file__).resolve().parent.parent.parent
#: Bundled data: textures, environment maps, toon ramps, small meshes.
RESOURCES_DIR = Path(os.environ.get("CRYSTAL_STUDIO_RESOURCES", PROJECT_ROOT / "resources"))
#: Bundled looks, one JSON scene each.
PRESETS_DIR = Path(os.environ.get("CRYSTAL_STUDIO_PRESETS", PROJECT_ROOT / "presets"))


def user_data_dir() -> Path:
    """The user's data folder (it need not exist); read at every call."""
    env = os.environ.get("CRYSTAL_STUDIO_DATA")
    return Path(env) if env else Path(platformdirs.user_data_dir(APP_NAME, appauthor=False))


def cache_dir() -> Path:
    """The per-user download cache (it need not exist); read at every call."""
    env = os.environ.get("CRYSTAL_STUDIO_CACHE")
    if env:
        return Path(env)
    return Path(platformdirs.user_cache_dir(APP_NAME, appauthor=False)) / "downloads"
