"""Render the bundled presets' thumbnails (presets/thumbnails/NAME.png, 160×160, 4 samples).

Usage: ``.venv/bin/python scripts/make_preset_thumbnails.py [NAME ...]``
"""

from __future__ import annotations

import sys

import crystal_studio as cs
from crystal_studio.images import save_image
from crystal_studio.presets import list_presets
from crystal_studio.resources import PRESETS_DIR

SIZE = 160


def main(names: list[str]) -> None:
    out = PRESETS_DIR / "thumbnails"
    out.mkdir(exist_ok=True)
    for name in names or list_presets():
        scene = cs.load_scene(name)
        frame = cs.render(scene, width=SIZE, height=SIZE, samples=4)
        save_image(out / f"{name}.png", frame.rgb)
        print(f"wrote {out / f'{name}.png'}")


if __name__ == "__main__":
    main(sys.argv[1:])
