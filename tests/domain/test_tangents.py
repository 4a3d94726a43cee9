"""Tangent frames: analytic directions, orthonormality, handedness, fallbacks, kernels
against their oracles, the TangentFrames contract and tangent statistics."""

from __future__ import annotations

import dataclasses
import math
import types

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from crystal_studio.errors import MeshError
from crystal_studio.mesh import Mesh, make_primitive
from crystal_studio.mesh.tangents import (
    MODES,
    TangentFrames,
    clear_tangent_cache,
    face_tangents,
    fallback_tangents,
    tangent_frames,
    tangent_stats,
)
from crystal_studio.mesh.tangents import mikktspace as mk
from crystal_studio.mesh.tangents import seed as sd
from crystal_studio.mesh.tangents.fallback import (
    finish_frames,
    mikktspace_default_tangents,
    unit_normals,
)
from crystal_studio.mesh.tangents.stats import _island_kernel, uv_winding

from . import tangent_oracles as oracle


def sphere(segments=64, rings=32) -> Mesh:
    return make_primitive({"primitive": "uv_sphere", "segments": segments, "rings": rings})


def mirrored_plane(n=8) -> Mesh:
    """The plane primitive with u = |x|: the left half (x < 0) is mirrored in UV."""
    m = make_primitive({"primitive": "plane", "subdivisions": n})
    uv = np.stack([np.abs(m.positions[:, 0]), m.uvs[:, 1]], 1)
    return dataclasses.replace(m, uvs=uv)


def bumpy_grid(n=10, jitter=0.05, seed=0, collapse=(), merge=()) -> Mesh:
    """A wavy sheet with jittered UVs; ``collapse`` triangles get one UV at all three
    corners, ``merge`` pairs of vertices get the same position (degenerate triangles)."""
    rng = np.random.default_rng(seed)
    m = make_primitive({"primitive": "plane", "subdivisions": n})
    p = m.positions.astype(np.float64)
    p[:, 1] = 0.2 * np.sin(3 * p[:, 0]) * np.cos(2 * p[:, 2])
    uv = m.uvs + rng.normal(0, jitter, m.uvs.shape)
    tri = m.triangles
    for f in collapse:
        uv[tri[f]] = uv[tri[f, 0]]
    for a, b in merge:
        p[b] = p[a]
    normals = np.asarray(m.normals) + rng.normal(0, 0.05, m.normals.shape)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return dataclasses.replace(m, positions=p, uvs=uv, normals=normals)


def assert_orthonormal(frames: TangentFrames, atol=1e-5):
    n = unit_normals(frames.mesh.normals)
    t = frames.tangents.astype(np.float64)
    b = frames.bitangents.astype(np.float64)
    for a in (frames.tangents, frames.bitangents, frames.signs):
        assert a.dtype == np.float32 and np.isfinite(a).all()
    np.testing.assert_allclose(np.linalg.norm(t, axis=1), 1.0, atol=atol)
    np.testing.assert_allclose(np.linalg.norm(b, axis=1), 1.0, atol=atol)
    np.testing.assert_allclose(np.einsum("ij,ij->i", t, n), 0.0, atol=atol)
    np.testing.assert_allclose(np.einsum("ij,ij->i", t, b), 0.0, atol=atol)
    assert set(np.unique(frames.signs)) <= {-1.0, 1.0}
    np.testing.assert_allclose(b, frames.signs[:, None] * np.cross(n, t), atol=atol)


# ----------------------------------------------------------------------------- analytic


@pytest.mark.parametrize("mode", ["seed", "mikktspace", "per_fragment"])
def test_sphere_tangents_follow_dp_du(mode):
    mesh = sphere()
    frames = tangent_frames(mesh, mode)
    p = frames.mesh.positions.astype(np.float64)
    # P(φ, θ) = (-sin φ cos θ, sin θ, -cos φ cos θ): ∂P/∂φ ∝ (-cos φ, 0, sin φ), ∂P/∂θ
    # points north. At the seam column u = 1 the same formula holds.
    phi = 2 * np.pi * frames.mesh.uvs[:, 0].astype(np.float64)
    dpdu = np.stack([-np.cos(phi), np.zeros_like(phi), np.sin(phi)], 1)
    away = np.abs(p[:, 1]) < 0.9
    angle = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", frames.tangents, dpdu), -1, 1)))
    seam = (frames.mesh.uvs[:, 0] == 0) | (frames.mesh.uvs[:, 0] == 1)
    assert (away & ~seam).sum() > 1000 and angle[away & ~seam].max() < 0.1
    # a seam vertex sees the faces on one side only: off by half a segment at most
    assert angle[away & seam].max() < 360 / 64 / 2 + 0.1
    north = np.einsum("ij,ij->i", frames.bitangents[away], np.tile([0, 1, 0], (away.sum(), 1)))
    assert (north > 0).all() and (frames.signs == 1).all()
    assert frames.fallback_count == 0 and frames.mesh.vertex_count == mesh.vertex_count


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", ["sphere", "icosphere", "cube", "mirrored", "bumpy"])
def test_frames_are_orthonormal(mode, name):
    mesh = {
        "sphere": lambda: sphere(24, 12),
        "icosphere": lambda: make_primitive({"primitive": "icosphere", "subdivisions": 2}),
        "cube": lambda: make_primitive({"primitive": "cube"}),
        "mirrored": mirrored_plane,
        "bumpy": lambda: bumpy_grid(collapse=(5, 6, 40), merge=((30, 31),)),
    }[name]()
    frames = tangent_frames(mesh, mode)
    assert_orthonormal(frames)
    assert frames.mode == mode


def test_mikktspace_signs_flip_exactly_on_the_mirrored_half():
    mesh = mirrored_plane(8)
    frames = tangent_frames(mesh, "mikktspace")
    fm = frames.mesh
    cx = fm.positions[fm.triangles][:, :, 0].mean(1)
    s = frames.signs[fm.triangles]
    assert (s[cx < 0] == -1).all() and (s[cx > 0] == 1).all()
    t = frames.tangents[fm.triangles]
    np.testing.assert_allclose(t[cx < 0], np.broadcast_to([-1, 0, 0], t[cx < 0].shape),
                               atol=1e-6)
    np.testing.assert_allclose(t[cx > 0], np.broadcast_to([1, 0, 0], t[cx > 0].shape),
                               atol=1e-6)
    # the 9 vertices on x = 0 are split in two (one per handedness)
    assert fm.vertex_count == mesh.vertex_count + 9
    np.testing.assert_array_equal(fm.positions[fm.triangles], mesh.positions[mesh.triangles])
    np.testing.assert_array_equal(fm.uvs[fm.triangles], mesh.uvs[mesh.triangles])
    stats = tangent_stats(mesh, frames)
    assert stats["handedness_flips"] == 64 and stats["mirrored_uv_islands"] == 1
    assert stats["uv_islands"] == 2 and stats["tangent_split_vertices"] == 9


def test_seed_signs_flip_off_the_mirror_line():
    mesh = mirrored_plane(8)
    frames = tangent_frames(mesh, "seed")
    x = mesh.positions[:, 0]
    assert (frames.signs[x < -0.1] == -1).all() and (frames.signs[x > 0.1] == 1).all()
    # on the mirror line the averaged tangents cancel: the fallback frame is used
    on_line = np.abs(x) < 1e-6
    assert frames.fallback_count >= 1 and frames.fallback_count <= on_line.sum()


# ----------------------------------------------------------------------------- fallback


@pytest.mark.parametrize("mode", MODES)
def test_mesh_without_uvs_falls_back_everywhere(mode):
    mesh = dataclasses.replace(sphere(16, 8), uvs=None)
    frames = tangent_frames(mesh, mode)
    assert frames.fallback_count == mesh.vertex_count
    assert_orthonormal(frames)
    np.testing.assert_allclose(frames.tangents, fallback_tangents(mesh.normals), atol=1e-6)
    assert (frames.signs == 1).all()
    stats = tangent_stats(mesh, frames)
    assert stats["tangent_fallback_count"] == mesh.vertex_count
    assert stats["mirrored_uv_islands"] is None


@pytest.mark.parametrize("mode", MODES)
def test_zero_area_uvs_fall_back_and_are_counted(mode):
    plane = make_primitive({"primitive": "plane", "subdivisions": 4})
    mesh = dataclasses.replace(plane, uvs=np.full((plane.vertex_count, 2), 0.25))
    frames = tangent_frames(mesh, mode)
    assert frames.fallback_count == frames.mesh.vertex_count == mesh.vertex_count
    assert_orthonormal(frames)
    # a +Y plane: both fallback constructions give +X
    np.testing.assert_allclose(frames.tangents, np.tile([1, 0, 0], (mesh.vertex_count, 1)),
                               atol=1e-7)
    # MikkTSpace's own default frame keeps its sign -1, as Blender reports it
    assert (frames.signs == (-1 if mode == "mikktspace" else 1)).all()


def test_degenerate_uv_triangles_borrow_from_neighbours_in_mikktspace():
    clean = bumpy_grid(jitter=0.0)
    # one triangle with all corners on one UV point: its corners take their neighbours'
    broken = dataclasses.replace(clean, uvs=np.array(clean.uvs))
    uv = np.array(clean.uvs)
    f = 57
    uv[clean.triangles[f]] = uv[clean.triangles[f]].mean(0)  # moves three vertices' UVs
    broken = dataclasses.replace(clean, uvs=uv)
    frames = tangent_frames(broken, "mikktspace")
    assert frames.fallback_count == 0
    assert_orthonormal(frames)


def test_fallback_is_continuous_and_deterministic():
    rng = np.random.default_rng(1)
    n = rng.normal(size=(2000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    n = n[n[:, 1] > -0.9]  # away from the single singular direction -Y
    d = n + rng.normal(scale=1e-4, size=n.shape)
    t0, t1 = fallback_tangents(n), fallback_tangents(d)
    assert np.abs(t0 - t1).max() < 1e-2
    np.testing.assert_array_equal(t0, fallback_tangents(n))
    for t in (t0, fallback_tangents([[0, -1, 0], [0, 0, 0], [1e-30, -1, 0]])):
        assert np.isfinite(t).all()
        np.testing.assert_allclose(np.linalg.norm(t, axis=1), 1, atol=1e-12)
    np.testing.assert_allclose(fallback_tangents([[0, 1, 0]]), [[1, 0, 0]])
    t = mikktspace_default_tangents(n)
    np.testing.assert_allclose(np.einsum("ij,ij->i", t, n), 0, atol=1e-12)
    assert (t[:, 0] > 0).all()


# ----------------------------------------------------------------------------- contract


def test_frames_contract_and_cache():
    mesh = mirrored_plane(4)
    frames = tangent_frames(mesh)
    assert frames.mode == "mikktspace"
    assert frames.mesh.triangle_count == mesh.triangle_count
    np.testing.assert_array_equal(frames.mesh.triangle_material, mesh.triangle_material)
    for a in (frames.tangents, frames.bitangents, frames.signs):
        assert not a.flags.writeable and len(a) == frames.mesh.vertex_count
    # a pure function of the content: an equal mesh gets equal frames, cached or not
    twin = dataclasses.replace(mesh)
    again = tangent_frames(twin)
    clear_tangent_cache()
    fresh = tangent_frames(twin)
    for other in (again, fresh):
        np.testing.assert_array_equal(other.tangents, frames.tangents)
        np.testing.assert_array_equal(other.mesh.triangles, frames.mesh.triangles)
    # no split: the input mesh itself
    s = sphere(8, 4)
    assert tangent_frames(s).mesh is s
    with pytest.raises(MeshError, match="unknown tangent mode 'blender'"):
        tangent_frames(s, "blender")


def test_stored_frames_come_back_as_they_are():
    mesh = sphere(8, 4)
    computed = tangent_frames(mesh, "seed")
    stored = computed.to_mesh()
    assert stored.has_tangents and stored.content_hash != mesh.content_hash
    frames = tangent_frames(stored, "mikktspace")
    assert frames.mode == "file" and frames.fallback_count == 0 and frames.mesh is stored
    assert frames.tangents is stored.tangents
    redone = tangent_frames(stored, "mikktspace", use_stored=False)
    assert redone.mode == "mikktspace" and not redone.mesh.has_tangents


def test_mesh_validates_stored_frames():
    mesh = sphere(8, 4)
    n = mesh.vertex_count
    t, b, s = np.zeros((n, 3)), np.zeros((n, 3)), np.ones(n)
    with pytest.raises(MeshError, match="together, missing bitangents"):
        dataclasses.replace(mesh, tangents=t, tangent_signs=s)
    with pytest.raises(MeshError, match=r"tangent_signs\[3\]: expected 1 or -1, found 0.5"):
        dataclasses.replace(mesh, tangents=t, bitangents=b, tangent_signs=np.r_[1, 1, 1, .5,
                                                                                 s[4:]])
    with pytest.raises(MeshError, match="tangent_signs: expected 43 rows like positions, found 5"):
        dataclasses.replace(mesh, tangents=t, bitangents=b, tangent_signs=s[:5])
    bad = t.copy()
    bad[0, 0] = np.nan
    with pytest.raises(MeshError, match="tangents: expected finite"):
        dataclasses.replace(mesh, tangents=bad, bitangents=b, tangent_signs=s)
    assert sphere(8, 4).content_hash == mesh.content_hash  # unchanged without frames


def test_face_tangents_of_the_plane():
    plane = make_primitive({"primitive": "plane", "subdivisions": 2})
    dpdu, dpdv, deg = face_tangents(plane)
    assert dpdu.dtype == dpdv.dtype == np.float32 and dpdu.shape == (plane.triangle_count, 3)
    # x = 2u - 1, z = 1 - 2v
    np.testing.assert_allclose(dpdu, np.tile([2, 0, 0], (len(dpdu), 1)), atol=1e-6)
    np.testing.assert_allclose(dpdv, np.tile([0, 0, -2], (len(dpdv), 1)), atol=1e-6)
    assert not deg.any()
    uv = np.array(plane.uvs)
    uv[plane.triangles[0]] = 0.5
    dpdu, _, deg = face_tangents(dataclasses.replace(plane, uvs=uv))
    assert deg[0] and (dpdu[0] == 0).all() and deg.sum() >= 1
    _, _, deg = face_tangents(dataclasses.replace(plane, uvs=None))
    assert deg.all()


# ----------------------------------------------------------------------------- oracles


def grid_meshes():
    yield bumpy_grid()
    yield bumpy_grid(jitter=0.15, seed=2, collapse=(3, 4, 9, 50), merge=((12, 13), (40, 52)))
    yield mirrored_plane(6)
    yield sphere(12, 6)
    yield make_primitive({"primitive": "icosphere", "subdivisions": 1})


@pytest.mark.parametrize("k", range(5))
def test_face_and_seed_kernels_match_their_oracles(k):
    mesh = list(grid_meshes())[k]
    eps = sd.uv_epsilon(mesh.uvs)
    dpdu, dpdv, deg = sd.face_derivatives(mesh.positions, mesh.uvs, mesh.triangles)
    o_u, o_v, o_deg = oracle.face_derivatives(mesh.positions, mesh.uvs, mesh.triangles, eps)
    np.testing.assert_array_equal(deg, o_deg)
    # near-zero UV areas are ill-conditioned: the 2x2 inverse and the closed form
    # differ by rounding times the condition number
    np.testing.assert_allclose(dpdu, o_u, rtol=2e-4, atol=1e-5)
    np.testing.assert_allclose(dpdv, o_v, rtol=2e-4, atol=1e-5)
    n = unit_normals(mesh.normals)
    t, s, fb = sd.seed_frames(n, mesh.triangles, dpdu, dpdv, deg)
    o_t, o_s, o_fb = oracle.seed_vertex_frames(n, mesh.triangles, dpdu.astype(float),
                                               dpdv.astype(float), deg)
    np.testing.assert_array_equal(fb, o_fb)
    np.testing.assert_allclose(t[~fb], o_t[~fb], atol=1e-6)
    np.testing.assert_array_equal(s[~fb], o_s[~fb])


def mikk_kernel_corners(mesh):
    cid, gt, gs, gv = mk.mikktspace_groups(mesh.positions, mesh.normals, mesh.uvs,
                                           mesh.triangles)
    ok = cid < len(gt)
    if not ok.any():
        return np.zeros((len(cid), 3)), np.ones(len(cid)), ok
    g = np.where(ok, cid, 0)
    return gt[g], np.where(ok, gs[g], 1.0), ok


def oracle_mikktspace(mesh):
    """The reference, with the kernel's rule for straight corners (mk.MIN_CORNER_ANGLE):
    a corner angle below it weighs 0, as in float32 MikkTSpace. Without the rule the
    oracle's float64 angle there is 0 or ~1e-8 by the last bit of a BLAS dot product,
    which differs between CPUs, and so does whether a group's tangent cancels."""
    def acos(c):
        angle = math.acos(c)
        return 0.0 if angle < mk.MIN_CORNER_ANGLE else angle

    shim = types.SimpleNamespace(**{**vars(math), "acos": acos})
    real, oracle.math = oracle.math, shim
    try:
        return oracle.mikktspace(mesh.positions, mesh.normals, mesh.uvs, mesh.triangles)
    finally:
        oracle.math = real


def assert_mikk_matches_oracle(mesh):
    """Kernel == reference per corner."""
    t, s, ok = mikk_kernel_corners(mesh)
    o_t, o_s, o_ok = oracle_mikktspace(mesh)
    np.testing.assert_array_equal(ok, o_ok)
    # float32 rounding, amplified where a face tangent is nearly along the normal
    np.testing.assert_allclose(t[ok], o_t[ok], atol=1e-4)
    np.testing.assert_array_equal(s[ok], o_s[ok])


@pytest.mark.parametrize("k", range(5))
def test_mikktspace_kernels_match_the_oracle(k):
    assert_mikk_matches_oracle(list(grid_meshes())[k])


def merged_grid(n, jitter, seed, collapse, merge):
    """bumpy_grid with the indices taken modulo the sheet's triangle / vertex counts."""
    m, nv = 2 * n * n, (n + 1) ** 2
    return bumpy_grid(n, jitter, seed, [c % m for c in collapse],
                      [(a % nv, b % nv) for a, b in merge])


@settings(max_examples=25, deadline=None)
@given(n=st.integers(2, 6), jitter=st.floats(0.0, 0.3), seed=st.integers(0, 10**6),
       collapse=st.lists(st.integers(0, 71), max_size=6),
       merge=st.lists(st.tuples(st.integers(0, 48), st.integers(0, 48)), max_size=3))
def test_mikktspace_matches_the_oracle_on_random_sheets(n, jitter, seed, collapse, merge):
    mesh = merged_grid(n, jitter, seed, collapse, merge)
    assert_mikk_matches_oracle(mesh)
    assert_orthonormal(tangent_frames(mesh, "mikktspace"))


# Vertices merged onto one position leave straight triangles (distinct, collinear
# corners); groups made only of their end corners have a zero tangent. Case 2's
# triangle 16 is one: with OPENBLAS_CORETYPE=SkylakeX the bare oracle's angle at its
# corner 1 was 1.5e-8 rad (a unit tangent), elsewhere 0 (a zero one).
@pytest.mark.parametrize("case", [(2, 0.0, 27835, [2], [(25, 0)]),
                                  (6, 0.1875, 0, [], [(38, 9)])])
def test_mikktspace_merged_vertices_match_the_oracle(case):
    mesh = merged_grid(*case)
    assert_mikk_matches_oracle(mesh)
    assert_orthonormal(tangent_frames(mesh, "mikktspace"))


def test_straight_corners_weigh_nothing():
    # Case 2's triangle 16 has three distinct, exactly collinear corners (not
    # degenerate for MikkTSpace): its end corners 0 and 1 have angle 0, each alone in
    # its group, so their group tangents are zero; the middle one (angle π) is not.
    mesh = merged_grid(6, 0.1875, 0, [], [(38, 9)])
    p = mesh.positions.astype(np.float64)[mesh.triangles[16]]
    assert len({tuple(q) for q in p}) == 3 and not np.cross(p[1] - p[0], p[2] - p[0]).any()
    cid, gt, _, _ = mk.mikktspace_groups(mesh.positions, mesh.normals, mesh.uvs,
                                         mesh.triangles)
    for c in (48, 49):
        assert cid[c] < len(gt) and not gt[cid[c]].any()
    assert np.linalg.norm(gt[cid[50]]) == pytest.approx(1.0)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.sampled_from([0.0, -0.0, 1.5])),
                min_size=1, max_size=40))
def test_weld_rows_matches_unique(rows):
    a = np.array([[x, y] for x, y in rows], dtype=np.float32)
    rep = mk.weld_rows(a)
    canon = a + np.float32(0.0)  # -0.0 -> 0.0
    for i in range(len(a)):
        j = int(np.flatnonzero((canon == canon[i]).all(1))[0])
        assert rep[i] == j


def test_split_kernel_matches_its_oracle():
    rng = np.random.default_rng(4)
    tri = rng.integers(0, 10, size=(30, 3)).astype(np.int32)
    cid = rng.integers(0, 3, size=90).astype(np.int64)
    new_tri, src, rep = mk.split_vertices(tri, 12, cid)
    # oracle: output vertices = (vertex, frame id) in order of vertex then first use
    expected = {}
    for v in range(12):
        ids = [int(cid[c]) for c in range(90) if tri[c // 3, c % 3] == v]
        for q in dict.fromkeys(ids) or [None]:
            expected[(v, q)] = len(expected)
    assert len(src) == len(expected)
    for c in range(90):
        f, i = divmod(c, 3)
        assert new_tri[f, i] == expected[(int(tri[f, i]), int(cid[c]))]
    for (v, q), k in expected.items():
        assert src[k] == v and (rep[k] < 0) == (q is None)
        if q is not None:
            assert cid[rep[k]] == q


def test_island_kernel_matches_bfs():
    for mesh in grid_meshes():
        w = mk.weld_rows(mesh.positions, mesh.uvs)[mesh.triangles]
        winding = uv_winding(mesh)
        labels, count = _island_kernel(np.ascontiguousarray(w), winding)
        o_labels, o_count = oracle.islands(w.tolist(), winding.tolist())
        assert count == o_count
        np.testing.assert_array_equal(labels, o_labels)


def test_finish_kernel_matches_numpy():
    rng = np.random.default_rng(5)
    nrm = rng.normal(size=(50, 3)).astype(np.float32)
    t = rng.normal(size=(50, 3))
    s = np.where(rng.random(50) < 0.5, -1.0, 1.0)
    fb = rng.random(50) < 0.2
    t32, b32, s32, out_fb = finish_frames(nrm, np.arange(50), t, s, fb)
    n = unit_normals(nrm)
    e = t - n * np.einsum("ij,ij->i", t, n)[:, None]
    e /= np.linalg.norm(e, axis=1, keepdims=True)
    np.testing.assert_array_equal(out_fb, fb)
    np.testing.assert_allclose(t32[~fb], e[~fb], atol=1e-6)
    np.testing.assert_allclose(t32[fb], fallback_tangents(nrm[fb]), atol=1e-6)
    np.testing.assert_allclose(b32, s32[:, None] * np.cross(n, t32), atol=1e-6)
    np.testing.assert_array_equal(s32[~fb], s[~fb])
