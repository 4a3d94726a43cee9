"""The Utah teapot, tessellated from Newell's bicubic Bézier patches.

A patch with control points b_ij (row i, column j) is

    P(s, t) = Σ_i Σ_j B_i(s) B_j(t) b_ij,   B(x) = ((1-x)³, 3x(1-x)², 3x²(1-x), x³),

and its normal is n = ∂P/∂t × ∂P/∂s (outward for this data set). Where a row of
control points collapses to one point (the lid's top, the bottom's centre) one
derivative vanishes; there the limit ∂P/∂t ≈ (s - s₀) ∂²P/∂s∂t gives the normal
±∂²P/∂s∂t × ∂P/∂s, which is finite.

UVs come from the patch parameters, laid out per part so that they are
continuous across neighbouring patches: the body (bottom, lower and upper body,
rim, v = 0 at the bottom's centre up to 1 at the opening) and the lid (v = 0 at
its edge up to 1 on the knob) use u around the axis as on the sphere (u = 0.5
facing +Z, the seam at -Z); the handle and the spout use u around their tube and
v along it. The four parts each cover the whole texture, overlapping.

The teapot is not watertight, and is not meant to be: the lid sits loose in
the opening (a gap between the lid's edge and the rim), the pot's inside is not
modelled (the rim ends in an open edge), and the handle and spout are open tubes
that pass into the body without joining it. Without the bottom (``bottom``
false: Newell's original 28 patches) the base is open too.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..model import Mesh
from ._common import grid_triangles, new_mesh
from .teapot_data import PARTS, PATCHES, POINTS

#: Patch index -> part name.
_PART_OF = {p: name for name, patches in PARTS.items() for p in patches}

#: Ring parts: (v at s = 0, v at s = 1); u goes around the Y axis with t.
_RING_V = {
    "bottom": (0.0, 0.25),
    "lower_body": (0.5, 0.25),
    "upper_body": (0.75, 0.5),
    "rim": (1.0, 0.75),
    "lid_knob": (1.0, 0.5),
    "lid": (0.5, 0.0),
}
#: Tube parts: (v at s = 0, v at s = 1); u = (k + t) / 2 around the tube (k: which half).
_TUBE_V = {
    "upper_handle": (0.0, 0.5),
    "lower_handle": (0.5, 1.0),
    "spout_body": (0.0, 0.5),
    "spout_tip": (0.5, 1.0),
}

#: Position, normal and uv tolerances of the weld between neighbouring patches.
_WELD_POS, _WELD_UV, _WELD_COS = 1e-7, 1e-7, 1.0 - 1e-8


def control_points(patch: int) -> np.ndarray:
    """The (4, 4, 3) control points of one patch, Newell's coordinates (Z up)."""
    pts = np.asarray(POINTS, dtype=np.float64)
    return pts[np.asarray(PATCHES[patch])].reshape(4, 4, 3)


def bernstein(x) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Bernstein polynomials and their derivatives at ``x``: two (n, 4) arrays."""
    x = np.asarray(x, dtype=np.float64).reshape(-1, 1)
    y = 1.0 - x
    b = np.concatenate([y**3, 3.0 * x * y**2, 3.0 * x**2 * y, x**3], axis=1)
    db = np.concatenate([-3.0 * y**2, 3.0 * y * (y - 2.0 * x), 3.0 * x * (2.0 * y - x),
                         3.0 * x**2], axis=1)
    return b, db


def evaluate_patch(control, s, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A bicubic Bézier patch and its derivatives at parameters (s, t).

    Parameters
    ----------
    control : array_like, (4, 4, 3)
        Control points b_ij, i along s, j along t.
    s, t : array_like, (n,)
        Parameters in [0, 1].

    Returns
    -------
    p, p_s, p_t, p_st : ndarray, (n, 3)
        P, ∂P/∂s, ∂P/∂t and ∂²P/∂s∂t.
    """
    b = np.asarray(control, dtype=np.float64)
    bs, dbs = bernstein(s)
    bt, dbt = bernstein(t)

    def ev(u, w):  # Σ_i Σ_j u_i w_j b_ij per parameter pair
        return np.einsum("ni,nj,ijk->nk", u, w, b)

    return ev(bs, bt), ev(dbs, bt), ev(bs, dbt), ev(dbs, dbt)


def patch_normals(control, s, t) -> np.ndarray:
    """Unit normals ∂P/∂t × ∂P/∂s of a patch, with the limit at collapsed edges.

    Parameters
    ----------
    control : array_like, (4, 4, 3)
    s, t : array_like, (n,)

    Returns
    -------
    ndarray, (n, 3)
        Finite unit normals, also where a row or column of control points is one
        point (there ∂P/∂t or ∂P/∂s vanishes and ±∂²P/∂s∂t takes its place).
    """
    s = np.asarray(s, dtype=np.float64).ravel()
    t = np.asarray(t, dtype=np.float64).ravel()
    _, ps, pt, pst = evaluate_patch(control, s, t)
    tol = 1e-9 * max(1.0, float(np.abs(control).max()))
    small_t = np.linalg.norm(pt, axis=1) < tol
    small_s = np.linalg.norm(ps, axis=1) < tol
    # ∂P/∂t ≈ (s - s₀) ∂²P/∂s∂t next to a collapsed row at s₀ ∈ {0, 1}; likewise for t.
    pt = np.where(small_t[:, None], np.where(s < 0.5, 1.0, -1.0)[:, None] * pst, pt)
    ps = np.where(small_s[:, None], np.where(t < 0.5, 1.0, -1.0)[:, None] * pst, ps)
    n = np.cross(pt, ps)
    length = np.linalg.norm(n, axis=1)
    bad = length < tol * tol
    if bad.any():  # both collapsed: step a little into the patch
        s2 = np.clip(s[bad], 1e-4, 1.0 - 1e-4)
        t2 = np.clip(t[bad], 1e-4, 1.0 - 1e-4)
        _, ps2, pt2, _ = evaluate_patch(control, s2, t2)
        n[bad] = np.cross(pt2, ps2)
        length[bad] = np.linalg.norm(n[bad], axis=1)
    return n / length[:, None]


def _patch_uv(patch: int, control: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Texture coordinates of a patch's grid points (see the module docstring)."""
    part = _PART_OF[patch]
    if part in _RING_V:
        v0, v1 = _RING_V[part]
        # u at the two ends of the widest row: multiples of 1/4 (the patch corners lie
        # on the axes); world (X, Z) = (x, -y), so the sphere's u is atan2(-x, y) / 2π.
        row = control[int(np.argmax(np.hypot(control[:, 0, 0], control[:, 0, 1])))]
        ends = np.round(4.0 * np.mod(np.arctan2(-row[[0, 3], 0], row[[0, 3], 1])
                                     / (2.0 * np.pi), 1.0)) / 4.0
        u0, u1 = np.mod(ends, 1.0)
        if abs(u1 - u0) > 0.5:  # the patch crosses the seam at u = 0 ≡ 1
            u0, u1 = (1.0, u1) if u0 == 0.0 else (u0, 1.0)
        u = u0 + (u1 - u0) * t
    else:
        v0, v1 = _TUBE_V[part]
        k = PARTS[part].index(patch)
        u = (k + t) / 2.0
    return np.stack([u, v0 + (v1 - v0) * s], axis=1)


@lru_cache(maxsize=8)
def _tessellate(level: int) -> tuple[np.ndarray, ...]:
    """Grid points of all 32 patches: positions, normals, uvs (Z up) and patch ids."""
    g = np.arange(level + 1) / level
    s, t = (a.ravel() for a in np.meshgrid(g, g, indexing="ij"))  # row-major: s rows
    pos, nrm, uvs = [], [], []
    for k in range(len(PATCHES)):
        c = control_points(k)
        p = evaluate_patch(c, s, t)[0]
        # A collapsed row is one point exactly (its Bernstein sum may round off it).
        for row, ss in ((0, 0.0), (3, 1.0)):
            if (c[row] == c[row, 0]).all():
                p[s == ss] = c[row, 0]
        pos.append(p)
        nrm.append(patch_normals(c, s, t))
        uvs.append(_patch_uv(k, c, s, t))
    return np.stack(pos), np.stack(nrm), np.stack(uvs)


def _weld(pos: np.ndarray, nrm: np.ndarray, uvs: np.ndarray):
    """Merge vertices whose position, uv and normal agree (within the tolerances).

    Returns the welded arrays and the new index of every input vertex. Vertices
    with the same position (to ``_WELD_POS``) also get bitwise equal positions.
    """
    pkey = np.round(pos / _WELD_POS).astype(np.int64)
    _, pfirst, pinv = np.unique(pkey, axis=0, return_index=True, return_inverse=True)
    pinv = pinv.ravel()
    pos = pos[pfirst][pinv]  # snap: one position per position class
    ukey = np.round(uvs / _WELD_UV).astype(np.int64)
    key = np.concatenate([pinv[:, None], ukey], axis=1)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inv = inv.ravel()
    rep = first[inv]  # the first vertex with this position and uv
    same = np.einsum("ij,ij->i", nrm, nrm[rep]) >= _WELD_COS
    # Those whose normal differs from their representative's stay on their own.
    vid = np.where(same, rep, np.arange(len(pos)))
    keep, new = np.unique(vid, return_inverse=True)
    return pos[keep], nrm[keep], uvs[keep], new.ravel(), pinv


def teapot(level: int, bottom: bool) -> Mesh:
    """The Utah teapot, Y up, spout towards +X, centred and scaled to unit size.

    Parameters
    ----------
    level : int
        Each patch is split into level × level quads.
    bottom : bool
        Include Crow's four bottom patches (Newell's original has none).

    Returns
    -------
    Mesh
        Welded where neighbouring patches agree in position, normal and uv; the
        degenerate triangles at the lid's top and the bottom's centre dropped.
        Its bounding box is centred at the origin with a largest half-extent of 1.
    """
    pos_z, nrm_z, uvs_all = _tessellate(level)
    # Unit size from all 32 patches, so that toggling the bottom moves nothing.
    lo, hi = pos_z.reshape(-1, 3).min(0), pos_z.reshape(-1, 3).max(0)
    centre, half = (lo + hi) / 2.0, float((hi - lo).max()) / 2.0
    patches = [k for k in range(len(PATCHES)) if bottom or _PART_OF[k] != "bottom"]
    per = (level + 1) ** 2
    to_world = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # (x, z, -y)
    pos = ((pos_z[patches] - centre) / half).reshape(-1, 3) @ to_world
    nrm = nrm_z[patches].reshape(-1, 3) @ to_world
    uvs = uvs_all[patches].reshape(-1, 2)
    grid = grid_triangles(level, level)
    tris = np.concatenate([grid + i * per for i in range(len(patches))])
    pos, nrm, uvs, new, pclass = _weld(pos, nrm, uvs)
    # Drop triangles with two corners at one point (the collapsed patch rows).
    pc = pclass[tris]
    ok = (pc[:, 0] != pc[:, 1]) & (pc[:, 1] != pc[:, 2]) & (pc[:, 2] != pc[:, 0])
    tris = new[tris[ok]]
    used, tris = np.unique(tris, return_inverse=True)
    return new_mesh("teapot", pos[used], nrm[used], uvs[used], tris.reshape(-1, 3))
