"""Write the bundled studio environment (resources/environments/studio.pfm).

Usage: ``.venv/bin/python scripts/make_studio_environment.py [--size 1024]``
"""

from __future__ import annotations

import argparse

from crystal_studio.hdr import save_pfm
from crystal_studio.textures.environment import STUDIO_PATH, studio_environment


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1024, help="width (height is half)")
    args = ap.parse_args()
    STUDIO_PATH.parent.mkdir(parents=True, exist_ok=True)
    save_pfm(STUDIO_PATH, studio_environment(args.size, args.size // 2))
    print(f"wrote {STUDIO_PATH}")


if __name__ == "__main__":
    main()
