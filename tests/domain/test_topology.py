"""Position-space topology statistics on hand-built meshes and against a slow oracle."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest

from crystal_studio.mesh import Mesh, make_primitive
from crystal_studio.mesh.topology import position_classes, topology_stats


def mesh_of(positions, triangles, uvs=None, normals=None) -> Mesh:
    positions = np.asarray(positions, dtype=np.float64)
    if normals is None:
        normals = np.tile([0.0, 0.0, 1.0], (len(positions), 1))
    return Mesh(positions=positions, normals=normals, uvs=uvs,
                triangles=np.asarray(triangles).reshape(-1, 3),
                triangle_material=np.zeros(len(triangles), dtype=np.int32))


TETRA = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
TETRA_FACES = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def test_tetrahedron_is_watertight_until_a_face_goes():
    stats = topology_stats(mesh_of(TETRA, TETRA_FACES))
    assert stats == {"edge_count": 6, "boundary_edges": 0, "non_manifold_edges": 0,
                     "inconsistent_edges": 0, "uv_seam_edges": None,
                     "duplicate_vertices": 0, "watertight": True}
    stats = topology_stats(mesh_of(TETRA, TETRA_FACES[:3]))
    assert stats["boundary_edges"] == 3 and stats["watertight"] is False


def test_a_triangle_soup_is_watertight_in_position_space():
    soup = np.asarray(TETRA, dtype=float)[np.asarray(TETRA_FACES)].reshape(-1, 3)
    stats = topology_stats(mesh_of(soup, np.arange(12).reshape(4, 3)))
    assert stats["watertight"] and stats["edge_count"] == 6
    # Twelve corners, four positions (all normals equal here): eight duplicates.
    assert stats["duplicate_vertices"] == 8


def test_uv_seam_between_two_triangles():
    # A quad split along 0-2; the right triangle has its own copies of 0 and 2.
    pos = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 0), (1, 1, 0)]
    tris = [(0, 1, 2), (4, 5, 3)]
    same = np.array([(0, 0), (1, 0), (1, 1), (0, 1), (0, 0), (1, 1)], dtype=float)
    stats = topology_stats(mesh_of(pos, tris, uvs=same))
    # Split in index space only: no seam, but the copies are duplicates.
    assert stats["uv_seam_edges"] == 0 and stats["duplicate_vertices"] == 2
    assert stats["boundary_edges"] == 4 and stats["edge_count"] == 5
    shifted = same.copy()
    shifted[5] = (0.5, 1.0)  # one end of the shared edge moves in UV space
    stats = topology_stats(mesh_of(pos, tris, uvs=shifted))
    assert stats["uv_seam_edges"] == 1 and stats["duplicate_vertices"] == 1


def test_non_manifold_and_inconsistent_edges():
    pos = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1)]
    fin = [(0, 1, 2), (1, 0, 3), (0, 1, 4)]  # three triangles on edge 0-1
    stats = topology_stats(mesh_of(pos, fin))
    assert stats["non_manifold_edges"] == 1 and not stats["watertight"]
    flipped = [(0, 1, 2), (0, 1, 3)]  # both go 0 -> 1: one of them is flipped
    stats = topology_stats(mesh_of(pos, flipped))
    assert stats["inconsistent_edges"] == 1 and stats["non_manifold_edges"] == 0


def test_collapsed_edges_are_not_edges():
    pos = [(0, 0, 0), (1, 0, 0), (1, 0, 0)]  # corners 1 and 2 coincide
    stats = topology_stats(mesh_of(pos, [(0, 1, 2)]))
    assert stats["edge_count"] == 1 and stats["boundary_edges"] == 0
    assert stats["non_manifold_edges"] == 0


def test_minus_zero_is_zero_and_normals_count_for_duplicates():
    ids, count = position_classes([(0.0, 0, 0), (-0.0, 0, 0), (0, 0, 1e-30)])
    assert ids.tolist() == [0, 0, 1] and count == 2
    pos = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 0)]
    nrm = [(0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 1, 0)]
    stats = topology_stats(mesh_of(pos, [(0, 1, 2), (3, 1, 2)], normals=nrm))
    assert stats["duplicate_vertices"] == 0  # same place, other normal: a hard edge


def _oracle(mesh: Mesh) -> dict:
    """The same counts with dictionaries, one triangle at a time."""
    pos = [tuple(p) for p in (mesh.positions + np.float32(0)).tolist()]
    cls: dict = {}
    pid = [cls.setdefault(p, len(cls)) for p in pos]
    faces = defaultdict(list)  # (lo, hi) -> [(forward, uv at lo, uv at hi)]
    for tri in mesh.triangles.tolist():
        for k in range(3):
            va, vb = tri[k], tri[(k + 1) % 3]
            a, b = pid[va], pid[vb]
            if a == b:
                continue
            lo_v, hi_v = (va, vb) if a < b else (vb, va)
            uv = None if mesh.uvs is None else (tuple(mesh.uvs[lo_v]), tuple(mesh.uvs[hi_v]))
            faces[(min(a, b), max(a, b))].append((a < b, uv))
    counts = {e: len(f) for e, f in faces.items()}
    rows = {tuple(r) for r in np.concatenate(
        [mesh.positions + np.float32(0), mesh.normals]
        + ([] if mesh.uvs is None else [mesh.uvs]), axis=1).tolist()}
    boundary = sum(c == 1 for c in counts.values())
    non_manifold = sum(c > 2 for c in counts.values())
    return {
        "edge_count": len(faces),
        "boundary_edges": boundary,
        "non_manifold_edges": non_manifold,
        "inconsistent_edges": sum(len(f) == 2 and f[0][0] == f[1][0] for f in faces.values()),
        "uv_seam_edges": None if mesh.uvs is None else sum(
            len(f) >= 2 and len({x[1] for x in f}) > 1 for f in faces.values()),
        "duplicate_vertices": mesh.vertex_count - len(rows),
        "watertight": mesh.triangle_count > 0 and boundary == 0 and non_manifold == 0,
    }


@pytest.mark.parametrize("seed", range(6))
def test_random_meshes_match_the_oracle(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 30))
    # Few distinct positions, normals and uvs, so that everything repeats.
    pos = rng.integers(0, 4, (n, 3)).astype(np.float64)
    nrm = np.eye(3)[rng.integers(0, 2, n)]
    uvs = rng.integers(0, 2, (n, 2)) * 0.5 if seed % 3 else None
    tris = rng.integers(0, n, (int(rng.integers(1, 60)), 3))
    mesh = mesh_of(pos, tris, uvs=uvs, normals=nrm)
    assert topology_stats(mesh) == _oracle(mesh)


@pytest.mark.parametrize("spec", [{"primitive": "uv_sphere", "segments": 9, "rings": 5},
                                  {"primitive": "teapot", "level": 2},
                                  {"primitive": "cylinder", "segments": 7}],
                         ids=lambda s: s["primitive"])
def test_primitives_match_the_oracle(spec):
    mesh = make_primitive(spec)
    assert topology_stats(mesh) == _oracle(mesh)


def test_uv_sphere_seams_are_the_meridian_and_the_poles():
    s, r = 10, 6
    stats = topology_stats(make_primitive({"primitive": "uv_sphere", "segments": s,
                                           "rings": r}))
    # Pole vertices split per segment: each pole's s edges are seams; so is the
    # meridian at u = 0 ≡ 1 between the inner rings (r - 2 edges).
    assert stats["uv_seam_edges"] == 2 * s + r - 2
