"""Fixtures for the robustness tests: an isolated cache / data folder and a local server."""

from __future__ import annotations

import pytest

from .httpserver import LocalServer


@pytest.fixture
def dirs(tmp_path, monkeypatch):
    """A fresh download cache and user data folder (never the real ones), downloads on."""
    cache, data = tmp_path / "cache", tmp_path / "data"
    data.mkdir()
    monkeypatch.setenv("CRYSTAL_STUDIO_CACHE", str(cache))
    monkeypatch.setenv("CRYSTAL_STUDIO_DATA", str(data))
    monkeypatch.delenv("CRYSTAL_STUDIO_OFFLINE", raising=False)
    return {"cache": cache, "data": data, "tmp": tmp_path}


@pytest.fixture
def limits(monkeypatch):
    """Short timeouts and a small size cap so hostile routes fail fast."""
    from crystal_studio.resources import download

    monkeypatch.setattr(download, "CONNECT_TIMEOUT", 2.0)
    monkeypatch.setattr(download, "READ_TIMEOUT", 0.5)
    monkeypatch.setattr(download, "HEADER_TIMEOUT", 0.8)
    monkeypatch.setattr(download, "TOTAL_TIMEOUT", 1.5)
    monkeypatch.setattr(download, "MAX_BYTES", 256 * 1024)
    monkeypatch.setattr(download, "MAX_REDIRECTS", 3)
    return download


@pytest.fixture(scope="module")
def server():
    with LocalServer() as srv:
        yield srv
