"""Procedural noise materials: marble, wood, grass and granite from Perlin noise.

The pattern (see :mod:`renderer.procedural` for the formulas) drives the base
colour, the specular strength and the shading normal (a bump from the pattern's
gradient), evaluated per sample in object space (no UVs needed, no seams) or UV
space.
"""

from __future__ import annotations

from typing import Literal

from .base import RGB, Flag, Integer, Number, SceneModel, Vec3, fld

__all__ = ["NOISE_PATTERNS", "NoiseMaterial"]

NOISE_PATTERNS = ("marble", "wood", "grass", "granite")


class NoiseMaterial(SceneModel):
    """A Perlin-noise pattern on colour, specular and normal."""

    enabled: Flag = fld(False, "Colour, specular and bump from a noise pattern.")
    pattern: Literal["marble", "wood", "grass", "granite"] = fld(
        "marble",
        "marble: turbulence-warped veins; wood: noisy rings about the object's y axis; "
        "grass: patches and blades; granite: speckles.",
    )
    space: Literal["object", "uv"] = fld(
        "object", "Where the pattern lives: object space (no UVs, no seams) or the UVs."
    )
    scale: Number = fld(
        2.0, "Noise cells per object unit (per UV unit in UV space; whole numbers tile).",
        gt=0, le=1000, step=0.1,
    )
    rotate_deg: Vec3 = fld(
        (0.0, 0.0, 0.0), "Turn of the pattern in object space (X, then Y, then Z): the "
        "veins' direction, the wood's axis.", unit="deg", step=1.0, widget="vector3",
    )
    offset: Vec3 = fld(
        (0.0, 0.0, 0.0), "Shift of the pattern in object units, after the turn (moves the "
        "wood's ring centre off the axis).", step=0.01, widget="vector3",
    )
    octaves: Integer = fld(4, "Octaves of fractal noise.", ge=1, le=8, step=1, widget="spin")
    persistence: Number = fld(
        0.5, "Amplitude factor from one octave to the next.", ge=0, le=1, step=0.01,
        widget="slider",
    )
    lacunarity: Number = fld(
        2.0, "Frequency factor from one octave to the next.", ge=1, le=4, step=0.1
    )
    seed: Integer = fld(
        0, "Noise seed (the permutation offset: the same seed gives the same pattern).",
        ge=0, le=255, widget="spin",
    )
    color_a: RGB = fld((0.92, 0.91, 0.88), "Linear RGB of the ground (marble, light wood, "
                       "dark grass, granite ground).")
    color_b: RGB = fld((0.78, 0.76, 0.74), "Linear RGB of the second tone (marble clouds, "
                       "ring wood, light grass, light grains).")
    color_c: RGB = fld((0.18, 0.18, 0.22), "Linear RGB of the accent (veins, grain, blade "
                       "tips, dark speckles).")
    frequency: Number = fld(
        1.0, "marble: veins per object unit; wood: rings per object unit; grass: blade "
        "detail (times the scale); granite: amount of dark speckle (0–1).",
        ge=0, le=100, step=0.05,
    )
    warp: Number = fld(
        2.0, "marble: turbulence warp of the veins; wood: noise in the rings; grass: patch "
        "contrast; granite: amount of light grains (0–1).", ge=0, le=20, step=0.05,
    )
    sharpness: Number = fld(
        4.0, "Exponent of the vein, ring or tip profile (higher is thinner); granite: "
        "speckle edge sharpness.", ge=0.1, le=64, step=0.1,
    )
    color_amount: Number = fld(
        1.0, "How much the pattern replaces the base colour (0 = not at all).", ge=0, le=1,
        step=0.01, widget="slider",
    )
    specular_variation: Number = fld(
        0.0, "Specular factor 1 − v·h over the pattern height h (veins, rings, speckles "
        "duller when positive).", ge=-1, le=1, step=0.01, widget="slider",
    )
    bump: Number = fld(
        0.0, "Bump strength from the pattern's gradient (0 = the normal is unchanged; "
        "negative engraves).", ge=-2, le=2, step=0.01, widget="slider",
    )
