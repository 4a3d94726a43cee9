"""The layers of DESIGN.md: renderer imports only numpy/numba/stdlib; no Qt below ui/."""

from __future__ import annotations

import ast
import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _imports(folder: Path):
    for path in folder.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for a in node.names:
                    yield path, a.name.split(".")[0]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                yield path, node.module.split(".")[0]


def test_renderer_imports_only_numpy_numba_and_stdlib():
    allowed = set(sys.stdlib_module_names) | {"numpy", "numba", "renderer", "__future__"}
    bad = [(p.name, m) for p, m in _imports(ROOT / "renderer") if m not in allowed]
    assert bad == []


def test_domain_never_imports_qt_or_pyvista():
    banned = {"PySide6", "shiboken6", "pyvista", "pyvistaqt", "vtk", "vtkmodules", "ui"}
    bad = [(p.name, m) for p, m in _imports(ROOT / "crystal_studio") if m in banned]
    assert bad == []


@pytest.mark.skipif(
    os.environ.get("CRYSTAL_STUDIO_BLOCK_QT") != "1",
    reason="only meaningful in the Qt-blocked session",
)
def test_qt_is_really_unimportable_here_and_rendering_works():
    with pytest.raises(ImportError):
        import PySide6  # noqa: F401
    with pytest.raises(ImportError):
        import pyvista  # noqa: F401
    import crystal_studio as cs

    frame = cs.render("crystal-sphere", width=32, height=32, samples=1)
    assert (frame.aovs["object_id"] >= 0).any()


def _modules_after(code: str) -> set[str]:
    """The modules a fresh interpreter holds after running ``code``."""
    import json
    import subprocess

    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys, json; print(json.dumps(sorted(sys.modules)))"],
        cwd=ROOT, capture_output=True, text=True, check=True, timeout=120,
    ).stdout
    return set(json.loads(out.splitlines()[-1]))


def test_scene_model_and_cli_start_without_numba_pillow_or_urllib3():
    # The studio window and `crystal-studio schema` need the scene model only; Numba
    # (0.5 s), Pillow and urllib3 load with the first render, image or download.
    mods = _modules_after(
        "import crystal_studio, crystal_studio.cli, crystal_studio.scene, renderer\n"
        "crystal_studio.load_scene('crystal-sphere')"
    )
    assert not {"numba", "PIL", "urllib3"} & mods


def test_lazy_entry_points_still_load_the_kernels():
    mods = _modules_after(
        "import crystal_studio, renderer\n"
        "assert callable(renderer.render_progressive) and callable(renderer.warm_up)\n"
        "from crystal_studio.mesh.tangents import tangent_stats, fallback_tangents"
    )
    assert {"numba", "renderer.progressive", "crystal_studio.mesh.tangents.stats"} <= mods
