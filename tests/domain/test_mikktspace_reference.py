"""Our MikkTSpace against Blender's (bpy 4.2 ``calc_tangents``) on stored reference data.

tests/data/mikktspace/ holds small OBJ meshes and, per mesh, Blender's tangent
and bitangent sign for every loop (made by scripts/mikktspace_reference.py); the
African head's reference uses the shared asset. A corner agrees when its tangent
is within 1° and its sign is equal. Where no MikkTSpace group reaches a corner
(zero-area UVs all around it) Blender reports the default tangent (1, 0, 0),
which is not perpendicular to the normal; there we compare with that tangent
projected onto the tangent plane.
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest

from crystal_studio.mesh import read_obj
from crystal_studio.mesh.tangents import tangent_frames
from crystal_studio.resources import PROJECT_ROOT

DATA = Path(__file__).resolve().parents[1] / "data" / "mikktspace"
SHARED = Path(os.environ.get("CRYSTAL_STUDIO_SHARED", PROJECT_ROOT.parent / "shared"))
HEAD = SHARED / "assets" / "african_head" / "african_head.obj"
NAMES = sorted(p.stem for p in DATA.glob("*.npz"))


def obj_of(name: str) -> Path:
    return HEAD if name == "african_head" else DATA / f"{name}.obj"


def agreement(path: Path, ref) -> tuple[float, float]:
    """(fraction within 1° of Blender's tangent, the same after projecting Blender's
    tangent onto our tangent plane); both also require equal signs."""
    mesh = read_obj(path)
    frames = tangent_frames(mesh, "mikktspace")
    v = frames.mesh.triangles[ref["triangle"], ref["corner"]]
    # the corners line up: same triangle order, same corner order
    np.testing.assert_array_equal(frames.mesh.positions[v], ref["position"])
    np.testing.assert_array_equal(frames.mesh.uvs[v], ref["uv"])
    t = frames.tangents[v].astype(np.float64)
    n = frames.mesh.normals[v].astype(np.float64)
    r = ref["tangent"].astype(np.float64)
    same_sign = frames.signs[v] == ref["sign"]

    def within(r):
        r = r / np.linalg.norm(r, axis=1, keepdims=True)
        return (np.einsum("ij,ij->i", t, r) > np.cos(np.radians(1.0))) & same_sign

    projected = r - n * np.einsum("ij,ij->i", r, n)[:, None]
    return within(r).mean(), within(projected).mean()


@pytest.mark.parametrize("name", NAMES)
def test_mikktspace_matches_blender(name):
    path = obj_of(name)
    if not path.exists():
        pytest.skip(f"{path} not found")
    raw, projected = agreement(path, np.load(DATA / f"{name}.npz"))
    assert projected >= 0.999, f"{name}: {projected:.2%} of corners within 1° of Blender"
    if name != "bumpy_grid":  # the one mesh with corners no group reaches
        assert raw == 1.0, f"{name}: {raw:.2%} of corners within 1° of Blender"


def test_reference_data_covers_the_hard_cases():
    assert {"uv_sphere", "torus", "mirrored_plane", "bumpy_grid", "african_head"} <= set(NAMES)
    mirrored = np.load(DATA / "mirrored_plane.npz")
    assert set(mirrored["sign"].tolist()) == {-1, 1}
    assert sum(p.stat().st_size for p in DATA.iterdir()) < 1_000_000


def test_mikktspace_matches_live_blender():
    pytest.importorskip("bpy")
    spec = importlib.util.spec_from_file_location(
        "mikktspace_reference", PROJECT_ROOT / "scripts" / "mikktspace_reference.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    for name in NAMES:
        path = obj_of(name)
        if path.exists():
            _, projected = agreement(path, script.blender_tangents(path))
            assert projected >= 0.999, name
