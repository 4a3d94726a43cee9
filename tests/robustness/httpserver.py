"""A real HTTP server on 127.0.0.1 (port chosen by the OS) with hostile routes.

Routes (``GET``):

``/file/<name>``        the bytes registered with :meth:`LocalServer.add` (200)
``/slow/<name>``        waits ``slow_s`` before answering (longer than the read timeout)
``/trickle/<name>``     headers at once, then one byte every 0.2 s
``/slow-headers/<name>`` the status line and headers one byte every 0.1 s (each gap is
                        shorter than the read timeout, the whole far longer)
``/truncated/<name>``   announces the full length, sends half, closes
``/huge``               announces ``huge_bytes`` in Content-Length (sends a little)
``/endless``            no Content-Length; streams zeros until the client goes away
``/loop``               302 to itself
``/redirect/<n>/<name>`` n 302 hops, then /file/<name>
``/to-file``            302 to file:///etc/passwd
``/status/<code>``      that status, empty body
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer


class _Handler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"
    server: _Server

    def log_message(self, *args):  # keep test output quiet
        pass

    def _send(self, code: int, body: bytes = b"", headers=None, length: int | None = None):
        self.send_response(code)
        for k, v in (headers or {}).items():
            self.send_header(k, v)
        self.send_header("Content-Length", str(len(body) if length is None else length))
        self.end_headers()
        self.wfile.write(body)

    def do_GET(self):  # noqa: N802 (http.server's name)
        srv = self.server
        path = self.path.split("?", 1)[0]
        srv.hits[path] += 1
        parts = path.strip("/").split("/")
        kind, rest = parts[0], parts[1:]
        name = "/".join(rest)
        try:
            if kind == "file" and name in srv.files:
                self._send(200, srv.files[name])
            elif kind == "slow":
                time.sleep(srv.slow_s)
                self._send(200, srv.files.get(name, b"late"))
            elif kind == "trickle":
                body = srv.files.get(name, b"x" * 100)
                self.send_response(200)
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                for b in body:
                    self.wfile.write(bytes([b]))
                    self.wfile.flush()
                    time.sleep(0.2)
            elif kind == "slow-headers":
                body = srv.files.get(name, b"late")
                head = (f"HTTP/1.1 200 OK\r\nContent-Length: {len(body)}\r\n"
                        f"X-Padding: {'p' * 60}\r\n\r\n").encode()
                for b in head:
                    self.wfile.write(bytes([b]))
                    self.wfile.flush()
                    time.sleep(0.1)
                self.wfile.write(body)
            elif kind == "truncated":
                body = srv.files.get(name, b"y" * 1000)
                self._send(200, body[: len(body) // 2], length=len(body))
                self.close_connection = True
            elif kind == "huge":
                self._send(200, b"z" * 1024, length=srv.huge_bytes)
                self.close_connection = True
            elif kind == "endless":
                self.send_response(200)
                self.send_header("Connection", "close")
                self.end_headers()
                self.close_connection = True
                chunk = b"\0" * 65536
                for _ in range(10_000):
                    self.wfile.write(chunk)
            elif kind == "loop":
                self._send(302, headers={"Location": "/loop"})
            elif kind == "redirect":
                n = int(rest[0])
                target = f"/redirect/{n - 1}/{'/'.join(rest[1:])}" if n > 1 else \
                    f"/file/{'/'.join(rest[1:])}"
                self._send(302, headers={"Location": target})
            elif kind == "to-file":
                self._send(302, headers={"Location": "file:///etc/passwd"})
            elif kind == "status":
                self._send(int(rest[0]))
            else:
                self._send(404, b"not found")
        except (BrokenPipeError, ConnectionResetError):
            pass


class _Server(ThreadingHTTPServer):
    daemon_threads = True
    block_on_close = False

    def __init__(self):
        super().__init__(("127.0.0.1", 0), _Handler)
        self.files: dict[str, bytes] = {}
        self.hits: Counter = Counter()
        self.slow_s = 3.0
        self.huge_bytes = 10 * 1024 * 1024 * 1024


class LocalServer:
    """Start with ``with LocalServer() as srv``; ``srv.url("/file/a.png")``."""

    def __init__(self):
        self._srv = _Server()
        self._thread = threading.Thread(target=self._srv.serve_forever, daemon=True)

    def __enter__(self) -> LocalServer:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def stop(self) -> None:
        self._srv.shutdown()
        self._srv.server_close()

    @property
    def port(self) -> int:
        return self._srv.server_address[1]

    def url(self, path: str) -> str:
        return f"http://127.0.0.1:{self.port}{path}"

    def add(self, name: str, data: bytes) -> str:
        """Serve ``data`` at /file/<name>; returns its URL."""
        self._srv.files[name] = data
        return self.url(f"/file/{name}")

    @property
    def hits(self) -> Counter:
        return self._srv.hits

    @property
    def server(self) -> _Server:
        return self._srv
