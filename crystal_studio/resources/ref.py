"""A reference to a file: a local path, a backup URL and the URL's checksum.

Scenes write it as a plain path string or as ``{"path": ..., "url": ..., "sha256": ...}``
(``path`` or ``url`` or both; ``sha256`` only with ``url``).
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from urllib.parse import urlsplit

from ..errors import ResourceError

#: The only URL schemes a resource may be downloaded from.
URL_SCHEMES = ("http", "https")
_HEX64 = re.compile(r"[0-9a-fA-F]{64}")
_KEYS = ("path", "url", "sha256")


def url_problem(url: str) -> str | None:
    """Why ``url`` cannot be downloaded (None when it is a usable http(s) URL)."""
    if not isinstance(url, str) or not url:
        return "expected a non-empty http:// or https:// URL"
    if any(c.isspace() or ord(c) < 32 for c in url):
        return "expected a URL without spaces or control characters"
    try:
        parts = urlsplit(url)
        port = parts.port  # raises ValueError for a bad port
    except ValueError as exc:
        return f"malformed URL ({exc})"
    scheme = parts.scheme.lower()
    if scheme not in URL_SCHEMES:
        shown = f"'{scheme}:'" if scheme else "no scheme"
        return f"unsupported URL scheme {shown}; expected http:// or https://"
    if not parts.hostname:
        return "expected a host name in the URL"
    del port
    return None


def check_url(url: str, source=None) -> str:
    """``url`` if it is an http(s) URL, else a :class:`ResourceError`."""
    problem = url_problem(url)
    if problem:
        raise ResourceError(problem, source=source or str(url)[:200])
    return url


def sha256_problem(value: str) -> str | None:
    """Why ``value`` is not a SHA-256 hex digest (None when it is one)."""
    if not isinstance(value, str) or not _HEX64.fullmatch(value):
        return "expected a SHA-256 checksum: 64 hexadecimal digits"
    return None


@dataclass(frozen=True)
class ResourceRef:
    """Where a file is: ``path`` (searched locally), ``url`` (downloaded), ``sha256``.

    At least one of ``path`` and ``url`` is given; ``sha256`` checks the download.
    """

    path: str | None = None
    url: str | None = None
    sha256: str | None = None

    def __post_init__(self) -> None:
        if self.path is None and self.url is None:
            raise ResourceError("expected a 'path' or a 'url'")
        if self.path is not None and (not isinstance(self.path, str) or not self.path):
            raise ResourceError(f"'path': expected a non-empty string, found {self.path!r}")
        if self.url is not None:
            check_url(self.url)
        if self.sha256 is not None:
            problem = sha256_problem(self.sha256)
            if problem:
                raise ResourceError(f"'sha256': {problem}", source=self.url or self.path)
            object.__setattr__(self, "sha256", self.sha256.lower())

    @property
    def label(self) -> str:
        """The path, or else the URL, for messages."""
        return self.path if self.path is not None else str(self.url)


def as_ref(value) -> ResourceRef:
    """A :class:`ResourceRef` from a path, a mapping or an object with those attributes.

    Raises
    ------
    ResourceError
        For any other value, unknown keys, or a bad URL or checksum.
    """
    if isinstance(value, ResourceRef):
        return value
    if isinstance(value, (str, os.PathLike)):
        return ResourceRef(path=os.fspath(value))
    if isinstance(value, Mapping):
        extra = sorted(str(k) for k in value if k not in _KEYS)
        if extra:
            raise ResourceError(f"unexpected key(s) {', '.join(map(repr, extra))}; expected "
                                "'path', 'url' and 'sha256'")
        fields = {k: value.get(k) for k in _KEYS}
    elif all(hasattr(value, k) for k in ("path", "url")):
        fields = {k: getattr(value, k, None) for k in _KEYS}
    else:
        raise ResourceError(f"expected a path or {{'path', 'url', 'sha256'}}, found "
                            f"{type(value).__name__}")
    if isinstance(fields["path"], os.PathLike):
        fields["path"] = os.fspath(fields["path"])
    return ResourceRef(**fields)
