"""Helpers shared by the benchmark scripts."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAD_DIR = ROOT.parent / "shared" / "assets" / "african_head"
