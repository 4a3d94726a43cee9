"""Fixtures for renderer tests: small analytic meshes and input builders (no domain layer)."""

from __future__ import annotations

import numpy as np
import pytest

from renderer import config as C
from renderer import layout as L
from renderer.inputs import (
    Camera,
    RenderInputs,
    Textures,
    background_row,
    default_flags,
    default_material,
    light_row,
)


def uv_sphere(segments=96, rings=48, radius=1.0):
    """A UV sphere: positions, normals, uvs, counter-clockwise triangles."""
    th = np.linspace(0, np.pi, rings + 1)  # from the north pole
    ph = np.linspace(0, 2 * np.pi, segments + 1)
    T, P = np.meshgrid(th, ph, indexing="ij")
    n = np.stack([np.sin(T) * np.cos(P), np.cos(T), -np.sin(T) * np.sin(P)], -1).reshape(-1, 3)
    uv = np.stack([P / (2 * np.pi), 1 - T / np.pi], -1).reshape(-1, 2)
    idx = np.arange((rings + 1) * (segments + 1)).reshape(rings + 1, segments + 1)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    tris = np.concatenate([np.stack([a, c, d], -1), np.stack([a, d, b], -1)])
    return n * radius, n, uv, tris


def make_inputs(
    positions,
    normals,
    uvs,
    tris,
    *,
    camera=None,
    lights=None,
    material=None,
    slots=None,
    background=None,
    flags=None,
    textures=None,
    tri_material=None,
    materials=None,
    aa_filter=C.FILTER_TENT,
    seed=0,
):
    """Build RenderInputs with sensible defaults for one object."""
    m, s = default_material() if material is None else material
    if materials is None:
        materials = m[None]
        slots = s[None] if slots is None else slots
    if lights is None:
        lights = [light_row(L.LIGHT_DIRECTIONAL, vector=(0, 0, -1))]
    return RenderInputs(
        positions=positions,
        normals=normals,
        uvs=uvs,
        triangles=tris,
        tri_material=np.zeros(len(tris), np.int32) if tri_material is None else tri_material,
        materials=materials,
        slots=slots,
        lights=np.array(lights, np.float32).reshape(-1, L.LIGHT_STRIDE),
        background=background_row() if background is None else background,
        flags=default_flags() if flags is None else flags,
        camera=Camera() if camera is None else camera,
        textures=Textures() if textures is None else textures,
        aa_filter=aa_filter,
        seed=seed,
    )


@pytest.fixture(scope="session")
def sphere():
    return uv_sphere()
