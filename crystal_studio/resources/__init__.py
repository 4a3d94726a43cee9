"""Resources: where referenced files (meshes, textures, environments) are found.

A scene references a file by a plain path or by ``{"path": ..., "url": ...,
"sha256": ...}``; :func:`resolve` finds it locally (scene folder, the user's data
folder, bundled ``resources/``) or downloads the URL into a per-user cache (see
:mod:`.resolve` for the exact order and :mod:`.download` for the limits).

Modules: :mod:`.locations` (folders), :mod:`.ref` (the reference type and URL
checks), :mod:`.download` (http(s) into the cache), :mod:`.resolve` (the search).
"""

from __future__ import annotations

from .download import cached_path, fetch
from .locations import PRESETS_DIR, PROJECT_ROOT, RESOURCES_DIR, cache_dir, user_data_dir
from .ref import URL_SCHEMES, ResourceRef, as_ref, check_url
from .resolve import local_candidates, resolve, resolve_path, search_dirs

__all__ = [
    "PRESETS_DIR",
    "PROJECT_ROOT",
    "RESOURCES_DIR",
    "URL_SCHEMES",
    "ResourceRef",
    "as_ref",
    "cache_dir",
    "cached_path",
    "check_url",
    "fetch",
    "local_candidates",
    "resolve",
    "resolve_path",
    "search_dirs",
    "user_data_dir",
]
