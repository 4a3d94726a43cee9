"""Test-session set-up shared by every test folder.

With ``CRYSTAL_STUDIO_BLOCK_QT=1`` (as ``scripts/test.sh`` runs the core
tests) PySide6, pyvista, pyvistaqt and vtk cannot be imported at all, which
proves that ``renderer`` and ``crystal_studio`` work without them.
"""

from __future__ import annotations

import importlib.abc
import os
import sys

BLOCKED = ("PySide6", "shiboken6", "pyvista", "pyvistaqt", "vtk", "vtkmodules")


class _BlockQt(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        if fullname.split(".")[0] in BLOCKED:
            raise ModuleNotFoundError(
                f"{fullname} is blocked in this test session (CRYSTAL_STUDIO_BLOCK_QT)"
            )
        return None


if os.environ.get("CRYSTAL_STUDIO_BLOCK_QT") == "1":
    sys.meta_path.insert(0, _BlockQt())
    for name in list(sys.modules):
        if name.split(".")[0] in BLOCKED:
            raise RuntimeError(f"{name} was imported before the Qt block was installed")


#: The Qt-blocked session never collects the GUI tests.
collect_ignore = ["ui"] if os.environ.get("CRYSTAL_STUDIO_BLOCK_QT") == "1" else []
