"""Upgrade scene JSON written by older versions to the current schema.

``MIGRATIONS[n]`` turns a version-``n`` scene dict into a version-``n+1`` one.
There are none yet: schema_version 1 is the first.
"""

from __future__ import annotations

import copy
from collections.abc import Callable

from ..errors import SceneError
from .errors_format import json_type_name, short_repr
from .model import CURRENT_SCHEMA_VERSION

__all__ = ["CURRENT_SCHEMA_VERSION", "MIGRATIONS", "migrate"]

#: version n -> function producing the version n+1 dict (may modify its argument).
MIGRATIONS: dict[int, Callable[[dict], dict]] = {}


def migrate(data: dict, source: str | None = None) -> dict:
    """Bring a scene dict to :data:`CURRENT_SCHEMA_VERSION`.

    Parameters
    ----------
    data : dict
        Scene JSON as loaded; not modified (a deep copy is migrated).
    source : str, optional
        The file or preset name, for error messages.

    Returns
    -------
    dict
        A new dict whose ``schema_version`` is the current one. A missing
        ``schema_version`` is taken to be 1.

    Raises
    ------
    SceneError
        If the version is not an integer, is newer than this Crystal Studio
        supports, or is older with no migration path.
    """
    if not isinstance(data, dict):
        raise SceneError(
            f"expected a JSON object at the top level, found {json_type_name(data)}", source=source
        )
    data = copy.deepcopy(data)
    version = data.get("schema_version", 1)
    if isinstance(version, bool) or not isinstance(version, int):
        raise SceneError(
            f"expected an integer, found {short_repr(version)}",
            source=source,
            location="schema_version",
        )
    if version > CURRENT_SCHEMA_VERSION:
        raise SceneError(
            f"schema_version {version} is newer than this Crystal Studio supports "
            f"({CURRENT_SCHEMA_VERSION}); update Crystal Studio",
            source=source,
            location="schema_version",
        )
    while version < CURRENT_SCHEMA_VERSION:
        step = MIGRATIONS.get(version)
        if step is None:
            raise SceneError(
                f"schema_version {version} is not supported (no migration to "
                f"{version + 1}); the oldest readable version is {_oldest()}",
                source=source,
                location="schema_version",
            )
        data = step(data)
        if not isinstance(data, dict):
            raise TypeError(f"migration from schema_version {version} did not return a dict")
        version += 1
        data["schema_version"] = version
    data["schema_version"] = CURRENT_SCHEMA_VERSION
    return data


def _oldest() -> int:
    version = CURRENT_SCHEMA_VERSION
    while version - 1 in MIGRATIONS:
        version -= 1
    return version
