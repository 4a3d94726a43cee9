"""Shadow visibility of the pixel-centre pass, reused by the AA samples where it is flat.

The centre pass (sample 0) records, per pixel and shadowed light, the lit fraction
V(x, y) it looked up (-1 where it looked up none: background, a light behind the
shading normal). Then, per pixel,

    U(x, y) = V(x, y)  if V(x, y) is 0 or 1 and equals V at all in-image 8-neighbours,
              -1       otherwise.

An AA sample lies inside its pixel, so inside the square of the 3×3 pixel centres
around it. When it also lies on the centre sample's screen triangle (the same plane,
the same offset and bias) and U ≥ 0, every filter around it was wholly lit (or wholly
shadowed), and the sample takes U instead of looking the map up again. Near a shadow
edge, in a penumbra, at a silhouette or a light's terminator U is -1 and the sample
looks up its own value, so edges keep their anti-aliasing. (Only 0 and 1: equal
fractions in between, 7/9 at all nine centres say, happen inside penumbrae too.) What
can differ from a lookup per sample is a shadow feature narrower than the pixel
spacing that falls between all nine centres.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from . import buffers
from . import config as C
from . import layout as L
from .threads import claim, parallel_items

#: Shading passes' modes: no reuse, record V (centre pass), read U (AA samples).
OFF, RECORD, REUSE = 0, 1, 2

_NO_SID = np.zeros((1, 1), np.int32)
_NO_VIS = np.zeros((1, 1, 1), np.float32)
_NO_CHANNEL = np.zeros(1, np.int32)


class SampleShadows(NamedTuple):
    """What one shading pass does with shadow visibility (a kernel bundle): ``mode`` (OFF,
    RECORD, REUSE), ``sid`` (the centre pass's screen-triangle ids), ``vis`` (k, H, W)
    float32 (V when recording, U when reusing) and ``channel`` (int32 per light: its slot
    in ``vis``, -1 for a light without a map)."""

    mode: int = OFF
    sid: np.ndarray = _NO_SID
    vis: np.ndarray = _NO_VIS
    channel: np.ndarray = _NO_CHANNEL

    @classmethod
    def record(cls, lights: np.ndarray, height: int, width: int) -> SampleShadows:
        """A centre pass's recorder, or OFF when no light has a shadow map."""
        mapped = lights[:, L.LIGHT_MAP] >= 0.0
        if not mapped.any():
            return cls()
        channel = np.where(mapped, np.cumsum(mapped) - 1, -1).astype(np.int32)
        vis = buffers.empty((int(mapped.sum()), height, width), np.float32)
        return cls(RECORD, _NO_SID, vis, channel)

    def for_samples(self, centre_sid: np.ndarray, cancel) -> SampleShadows:
        """The AA samples' reuse of what this recorder saw (OFF when it was OFF)."""
        if self.mode != RECORD:
            return SampleShadows()
        return SampleShadows(REUSE, centre_sid, flat_visibility(self.vis, cancel), self.channel)


def flat_visibility(vis: np.ndarray, cancel) -> np.ndarray:
    """U from V (see the module docstring): float32 (k, H, W)."""
    out = buffers.empty(vis.shape, np.float32)
    parallel_items(_flat, vis.shape[0] * vis.shape[1], vis, out, cancel)
    return out


@njit(**C.INLINE)
def _flat_at(vis, c, y, yu, yd, x, xl, xr):
    # U at one pixel; & rather than "and", so the row loop can vectorise.
    v = vis[c, y, x]
    flat = (
        ((v == 0.0) | (v == 1.0))
        & (vis[c, y, xl] == v)
        & (vis[c, y, xr] == v)
        & (vis[c, yu, xl] == v)
        & (vis[c, yu, x] == v)
        & (vis[c, yu, xr] == v)
        & (vis[c, yd, xl] == v)
        & (vis[c, yd, x] == v)
        & (vis[c, yd, xr] == v)
    )
    return v if flat else np.float32(-1.0)


@njit(**C.FAST_KERNEL)
def _flat(counter, vis, out, cancel):
    # One (light, row) per item. Neighbours outside the image are replaced by the
    # pixel's own row or column (clamped indices): "every in-image neighbour".
    k, h, w = vis.shape
    while True:
        item = claim(counter)
        if item >= k * h or cancel[0]:
            return
        c, y = item // h, item % h
        yu, yd = max(y - 1, 0), min(y + 1, h - 1)
        out[c, y, 0] = _flat_at(vis, c, y, yu, yd, 0, 0, min(1, w - 1))
        for x in range(1, w - 1):
            out[c, y, x] = _flat_at(vis, c, y, yu, yd, x, x - 1, x + 1)
        if w > 1:
            out[c, y, w - 1] = _flat_at(vis, c, y, yu, yd, w - 1, w - 2, w - 1)
