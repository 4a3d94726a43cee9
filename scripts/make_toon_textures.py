"""Generate the bundled X-Toon textures into resources/toon/ (256 × 128 sRGB PNGs).

x is the tone (n·l, 0 left … 1 right), y the detail D (1 at the top row, 0 at the
bottom: the texture's v axis). Each is built from smooth band functions:

- classic-depth: three crisp bands at D = 1 that blur into one flat mid tone as D → 0
  (depth detail: far surfaces lose their shading, as in the paper's Fig. 5);
- backlit-rim: cool bands, with a warm bright rim where D (orientation |n·v|^r) is low;
- metal: dark, streaky metal with a sharp bright highlight at high D (highlight detail);
- plastic-highlight: two soft bands and a white highlight disc at high tone and D.

Usage: ``.venv/bin/python scripts/make_toon_textures.py``
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from crystal_studio.images import save_image  # noqa: E402

OUT = Path(__file__).resolve().parents[1] / "resources" / "toon"
W, H = 256, 128


def _grid():
    t = (np.arange(W) + 0.5) / W
    d = 1.0 - (np.arange(H) + 0.5) / H  # row 0 on top is D = 1
    return np.meshgrid(t, d)


def _bands(t, edges, tones, softness):
    # Piecewise-constant tones with smoothstep transitions of the given width.
    out = np.full_like(t, tones[0])
    for e, a, b in zip(edges, tones[:-1], tones[1:], strict=True):
        k = np.clip((t - e) / np.maximum(softness, 1e-4) + 0.5, 0, 1)
        out = out + (b - a) * k * k * (3 - 2 * k)
    return out


def classic_depth():
    t, d = _grid()
    soft = 0.02 + 0.6 * (1 - d) ** 2
    v = _bands(t, (0.3, 0.65), (0.18, 0.55, 1.0), soft)
    v = d * v + (1 - d) * 0.55  # far: one flat tone
    return np.stack([v, v * 0.97, v * 0.92], -1)


def backlit_rim():
    t, d = _grid()
    base = _bands(t, (0.35, 0.7), (0.12, 0.42, 0.8), 0.03)
    rim = np.clip((0.35 - d) / 0.2, 0, 1) ** 1.5 * (0.35 + 0.65 * t)
    cool = np.array([0.55, 0.7, 1.0])
    warm = np.array([1.0, 0.78, 0.45])
    return base[..., None] * cool * (1 - rim[..., None]) + rim[..., None] * warm * 1.1


def metal():
    t, d = _grid()
    streak = 0.08 + 0.5 * t**1.5 + 0.06 * np.sin(18 * t)
    spec = np.clip((d - 0.82) / 0.06, 0, 1)
    v = streak * (1 - spec) + spec * 1.2
    return np.stack([v * 0.92, v * 0.95, v], -1)


def plastic_highlight():
    t, d = _grid()
    v = _bands(t, (0.45,), (0.25, 0.85), 0.05)
    spot = ((t - 1.0) ** 2 / 0.09 + (d - 1.0) ** 2 / 0.04) < 1
    v = np.where(spot, 1.3, v)
    return np.stack([v, v, v], -1)


TEXTURES = {
    "classic-depth": classic_depth,
    "backlit-rim": backlit_rim,
    "metal": metal,
    "plastic-highlight": plastic_highlight,
}


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for name, make in TEXTURES.items():
        rgb = np.clip(make(), 0, None).astype(np.float32)
        save_image(OUT / f"{name}.png", rgb)  # linear → sRGB 8-bit
        print(f"wrote {OUT / f'{name}.png'}")


if __name__ == "__main__":
    main()
