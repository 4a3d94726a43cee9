"""Download a resource over http(s) into the per-user cache, once.

A URL's file lives at ``cache_dir() / sha256(url) / <safe name>``: the folder is a
hash of the whole URL, the name the URL's last path segment reduced to
``[A-Za-z0-9._-]`` (so its suffix tells the loaders the format), never a path
that leaves the cache. Downloads stream into a temporary file beside it that
is checked (size, length, SHA-256) and only then renamed into place, so the
cache never holds a partial or wrong file. A cached copy is used without any
network access (offline too); with a ``sha256`` it is checked first.

Limits (module attributes, so tests and embedders can change them; the timeouts also by
environment variable): :data:`CONNECT_TIMEOUT`, :data:`READ_TIMEOUT` (longest silence
between bytes), :data:`HEADER_TIMEOUT` (from the request to its last header, so a server
that trickles its headers byte by byte cannot hold a download), :data:`TOTAL_TIMEOUT` (a
whole download), :data:`MAX_BYTES`, :data:`MAX_REDIRECTS`. A watchdog shuts the socket
when the header or the total deadline passes, whatever the server sends.
``CRYSTAL_STUDIO_OFFLINE=1`` forbids downloading (the cache is still used).
"""

from __future__ import annotations

import hashlib
import os
import re
import threading
import time
from pathlib import Path
from urllib.parse import unquote, urljoin, urlsplit

from ..atomic import atomic_path
from ..errors import ResourceError
from .locations import cache_dir
from .ref import check_url, url_problem


def _seconds(name: str, default: float) -> float:
    try:
        value = float(os.environ.get(name, default))
    except ValueError:
        return default
    return value if value > 0 else default


#: Seconds to wait for a TCP (and TLS) connection (``CRYSTAL_STUDIO_CONNECT_TIMEOUT``).
CONNECT_TIMEOUT = _seconds("CRYSTAL_STUDIO_CONNECT_TIMEOUT", 10.0)
#: Seconds the server may stay silent before the download is abandoned
#: (``CRYSTAL_STUDIO_READ_TIMEOUT``).
READ_TIMEOUT = _seconds("CRYSTAL_STUDIO_READ_TIMEOUT", 20.0)
#: Seconds from sending a request to its last response header
#: (``CRYSTAL_STUDIO_HEADER_TIMEOUT``).
HEADER_TIMEOUT = _seconds("CRYSTAL_STUDIO_HEADER_TIMEOUT", 15.0)
#: Seconds a whole download (all redirects and the body) may take
#: (``CRYSTAL_STUDIO_DOWNLOAD_TIMEOUT``).
TOTAL_TIMEOUT = _seconds("CRYSTAL_STUDIO_DOWNLOAD_TIMEOUT", 120.0)
#: The largest file downloaded, in bytes.
MAX_BYTES = 256 * 1024 * 1024
#: How many redirects are followed.
MAX_REDIRECTS = 5
_CHUNK = 64 * 1024
_REDIRECTS = (301, 302, 303, 307, 308)
_SAFE = re.compile(r"[^A-Za-z0-9._-]+")

_pool = None  # the urllib3 PoolManager, made by the first download
_locks: dict[str, threading.Lock] = {}
_locks_guard = threading.Lock()
# (path, mtime_ns, size) -> sha256 of a cached file, so a reused file is hashed once.
_digests: dict[tuple, str] = {}


_active = threading.local()  # the watchdog of this thread's download


class _Watchdog:
    """Shuts the socket of this thread's download when a deadline passes.

    urllib3's timeouts bound each socket operation, not a phase: a server that sends a
    header byte every few seconds never trips them. The watchdog's timer closes the
    socket, so the blocked read returns at once and the download fails with its reason.
    """

    def __init__(self) -> None:
        self.sock = None
        self.timer: threading.Timer | None = None
        self.fired = False
        self.on_connect: tuple[float, float] | None = None  # (seconds, deadline)
        self._lock = threading.Lock()

    def watch(self, sock) -> None:
        """The connection is up: watch its socket; the header clock starts now."""
        with self._lock:
            self.sock = sock
            fired = self.fired
        if fired:
            self._shut()
        elif self.on_connect is not None:
            seconds, deadline = self.on_connect
            self.arm(min(seconds, deadline - time.monotonic()))

    def arm(self, seconds: float) -> None:
        self.cancel()
        self.timer = threading.Timer(max(seconds, 0.0), self._fire)
        self.timer.daemon = True
        self.timer.start()

    def cancel(self) -> None:
        if self.timer is not None:
            self.timer.cancel()
            self.timer = None

    def _fire(self) -> None:
        with self._lock:
            self.fired = True
        self._shut()

    def _shut(self) -> None:
        import socket

        sock = self.sock
        if sock is not None:
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass


def _watched_pools(urllib3) -> dict:
    """Connection pools whose connections hand their socket to the thread's watchdog."""

    def connect(cls):
        class Watched(cls):
            def connect(self):
                super().connect()
                dog = getattr(_active, "dog", None)
                if dog is not None:
                    dog.watch(self.sock)

        return Watched

    class Pool(urllib3.HTTPConnectionPool):
        ConnectionCls = connect(urllib3.connection.HTTPConnection)

    class TLSPool(urllib3.HTTPSConnectionPool):
        ConnectionCls = connect(urllib3.connection.HTTPSConnection)

    return {"http": Pool, "https": TLSPool}


def _http():
    """urllib3 and the shared pool, imported on the first download (not at start-up)."""
    global _pool
    import urllib3

    if _pool is None:
        pool = urllib3.PoolManager(num_pools=4, maxsize=4, retries=False)
        pool.pool_classes_by_scheme = _watched_pools(urllib3)
        _pool = pool
    return urllib3, _pool


def offline() -> bool:
    """True when ``CRYSTAL_STUDIO_OFFLINE`` forbids downloads."""
    return os.environ.get("CRYSTAL_STUDIO_OFFLINE", "").strip().lower() in ("1", "true", "yes")


def safe_name(url: str) -> str:
    """The file name a URL is cached under: its last path segment, made harmless."""
    segment = unquote(urlsplit(url).path).replace("\\", "/").rsplit("/", 1)[-1]
    name = _SAFE.sub("_", segment).lstrip(".")
    if len(name) > 100:
        stem, dot, suffix = name.rpartition(".")
        name = (stem[: 90] + dot + suffix[:9]) if dot and len(suffix) <= 9 else name[:100]
    return name or "download"


def cached_path(url: str, suffix: str = "") -> Path:
    """Where the download of ``url`` is (or will be) cached.

    ``suffix`` (such as ``".obj"``, from the entry's path) is added to a name
    that has none, so the loaders can tell the format.

    Raises
    ------
    ResourceError
        For a URL that is not http(s), or if the name would leave the cache.
    """
    check_url(url)
    root = cache_dir()
    folder = root / hashlib.sha256(url.encode("utf-8")).hexdigest()
    name = safe_name(url)
    suffix = _SAFE.sub("_", suffix)[:10]
    if suffix.startswith(".") and len(suffix) > 1 and "." not in name:
        name += suffix
    target = folder / name
    # By construction the name has no separators and no leading dot; check anyway.
    if target.parent != folder or os.path.normpath(target) != os.fspath(target):
        raise ResourceError("refusing a cache path outside the cache", source=url)
    return target


def file_sha256(path: Path) -> str:
    """SHA-256 hex digest of a file (remembered by path, mtime and size)."""
    st = path.stat()
    key = (os.fspath(path), st.st_mtime_ns, st.st_size)
    digest = _digests.get(key)
    if digest is None:
        h = hashlib.sha256()
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
        digest = _digests[key] = h.hexdigest()
    return digest


def _lock(url: str) -> threading.Lock:
    with _locks_guard:
        return _locks.setdefault(url, threading.Lock())


def _usable(target: Path, sha256: str | None) -> bool:
    try:
        if not target.is_file():
            return False
        return sha256 is None or file_sha256(target) == sha256
    except OSError:
        return False


def fetch(url: str, *, sha256: str | None = None, what: str = "file", suffix: str = "") -> Path:
    """The local copy of ``url``: the cached one, else a fresh download.

    Parameters
    ----------
    url : str
        An http:// or https:// URL.
    sha256 : str, optional
        Expected SHA-256 hex digest of the file. A cached copy that does not
        match is downloaded again; a download that does not match is refused.
    what : str
        What the file is, for messages ("mesh", "texture" ...).
    suffix : str
        See :func:`cached_path`.

    Raises
    ------
    ResourceError
        Bad URL, offline with nothing cached, network error, HTTP error,
        too large, truncated, too many redirects, or checksum mismatch.
    """
    sha256 = sha256.lower() if sha256 else None
    target = cached_path(url, suffix)
    if _usable(target, sha256):
        return target
    if offline():
        raise ResourceError(f"{what}: not in the download cache and downloads are off "
                            "(CRYSTAL_STUDIO_OFFLINE)", source=url)
    with _lock(url):
        if _usable(target, sha256):  # another thread fetched it meanwhile
            return target
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ResourceError(f"cannot create the download cache {target.parent}: "
                                f"{exc.strerror or exc}", source=url) from None
        _download(url, target, sha256, what)
    return target


def _mib(n: float) -> str:
    return f"{n / (1024 * 1024):.3g} MiB"


def _network_error(exc: Exception, timeout: float) -> str:
    urllib3, _ = _http()
    # NewConnectionError derives from ConnectTimeoutError: test it first.
    if isinstance(exc, urllib3.exceptions.NewConnectionError):
        reason = str(exc).rsplit(": ", 1)[-1]
        return f"network error: cannot connect ({reason})"
    if isinstance(exc, urllib3.exceptions.ConnectTimeoutError):
        return f"network error: no connection within {timeout:g} s"
    if isinstance(exc, urllib3.exceptions.ReadTimeoutError):
        return f"network error: the server sent nothing for {READ_TIMEOUT:g} s"
    if isinstance(exc, urllib3.exceptions.SSLError):
        return f"network error: TLS failed ({exc})"
    if isinstance(exc, urllib3.exceptions.ProtocolError):
        return f"network error: connection broken ({exc.args[0] if exc.args else exc})"
    return f"network error: {exc.__class__.__name__}: {exc}"


def _download(url: str, target: Path, sha256: str | None, what: str) -> None:
    dog = _active.dog = _Watchdog()
    try:
        _request(url, target, sha256, what, dog)
    finally:
        dog.cancel()
        _active.dog = None


def _request(url: str, target: Path, sha256: str | None, what: str, dog: _Watchdog) -> None:
    urllib3, pool = _http()
    start = time.monotonic()
    deadline = start + TOTAL_TIMEOUT
    current = url
    # One connection per request: an abandoned body never poisons a pooled connection.
    headers = {"User-Agent": "crystal-studio", "Accept-Encoding": "identity",
               "Connection": "close"}
    for _hop in range(MAX_REDIRECTS + 1):
        left = deadline - time.monotonic()
        if left <= 0:
            raise ResourceError(f"{what}: download took longer than {TOTAL_TIMEOUT:g} s",
                                source=url)
        timeout = urllib3.Timeout(connect=min(CONNECT_TIMEOUT, left),
                                  read=min(READ_TIMEOUT, left))
        dog.fired = False
        dog.on_connect = (HEADER_TIMEOUT, deadline)
        dog.arm(left)  # until the connection is up (urllib3 bounds the connect itself)
        try:
            resp = pool.request("GET", current, headers=headers, preload_content=False,
                                 redirect=False, retries=False, timeout=timeout)
        except (urllib3.exceptions.HTTPError, OSError, ValueError) as exc:
            if dog.fired:
                limit = min(HEADER_TIMEOUT, TOTAL_TIMEOUT)
                raise ResourceError(f"{what}: network error: no complete response headers "
                                    f"within {limit:g} s", source=current) from None
            if isinstance(exc, urllib3.exceptions.HTTPError):
                raise ResourceError(f"{what}: {_network_error(exc, CONNECT_TIMEOUT)}",
                                    source=current) from None
            raise ResourceError(f"{what}: network error: {exc}", source=current) from None
        dog.on_connect = None
        dog.arm(deadline - time.monotonic())  # the body: until the total deadline
        try:
            if resp.status in _REDIRECTS:
                location = resp.headers.get("Location")
                if not location:
                    raise ResourceError(f"{what}: HTTP {resp.status} redirect without a "
                                        "Location", source=current)
                nxt = urljoin(current, location)
                problem = url_problem(nxt)
                if problem:
                    raise ResourceError(f"{what}: refused a redirect to {nxt[:200]!r}: "
                                        f"{problem}", source=url)
                current = nxt
                continue
            if resp.status != 200:
                reason = f" {resp.reason}" if resp.reason else ""
                raise ResourceError(f"{what}: download failed: HTTP {resp.status}{reason}",
                                    source=current)
            try:
                _save_body(resp, url, target, sha256, what, deadline)
            except ResourceError:
                if dog.fired:
                    raise ResourceError(f"{what}: download took longer than "
                                        f"{TOTAL_TIMEOUT:g} s", source=url) from None
                raise
            return
        finally:
            # Never reuse a connection (the server may close it, a body may be unread).
            resp.close()
            resp.release_conn()
    raise ResourceError(f"{what}: download failed: more than {MAX_REDIRECTS} redirects "
                        "(a redirect loop?)", source=url)


def _save_body(resp, url: str, target: Path, sha256: str | None, what: str,
               deadline: float) -> None:
    urllib3, _ = _http()
    length_header = resp.headers.get("Content-Length")
    length = None
    if length_header is not None:
        try:
            length = int(length_header)
        except ValueError:
            length = None
    if length is not None and length > MAX_BYTES:
        raise ResourceError(f"{what}: too large: {_mib(length)} (Content-Length); the limit "
                            f"is {_mib(MAX_BYTES)}", source=url)
    digest = hashlib.sha256()
    received = 0
    try:
        with atomic_path(target) as tmp, open(tmp, "wb") as fh:
            while True:
                try:
                    chunk = resp.read1(_CHUNK)
                except urllib3.exceptions.HTTPError as exc:
                    if isinstance(exc, urllib3.exceptions.ProtocolError) and length:
                        raise ResourceError(
                            f"{what}: download truncated: the connection closed after "
                            f"{received} of {length} bytes", source=url) from None
                    raise ResourceError(f"{what}: {_network_error(exc, CONNECT_TIMEOUT)}",
                                        source=url) from None
                if not chunk:
                    break
                received += len(chunk)
                if received > MAX_BYTES:
                    raise ResourceError(f"{what}: too large: more than {_mib(MAX_BYTES)} "
                                        "(the download limit)", source=url)
                if time.monotonic() > deadline:
                    raise ResourceError(f"{what}: download took longer than "
                                        f"{TOTAL_TIMEOUT:g} s ({received} bytes received)",
                                        source=url)
                digest.update(chunk)
                fh.write(chunk)
            if length is not None and received != length:
                raise ResourceError(f"{what}: download truncated: received {received} of "
                                    f"{length} bytes", source=url)
            got = digest.hexdigest()
            if sha256 is not None and got != sha256:
                raise ResourceError(f"{what}: checksum mismatch: expected sha256 {sha256}, "
                                    f"the download has {got}", source=url)
    except OSError as exc:
        raise ResourceError(f"{what}: cannot write the download cache: "
                            f"{exc.strerror or exc}", source=url) from None
