"""How the studio shows a linear render: exposure, false colour and a histogram (Qt-free).

Everything here reads a linear float32 H×W×3 image and returns new arrays: the
display never changes the render it shows, nor what Save Image writes.

- :func:`expose` scales linear radiance by ``2**stops`` (photographic stops).
- :func:`display_rgb8` encodes the exposed image to 8-bit sRGB, as the render panel
  shows it (or maps it to false colour).
- :func:`false_colour_rgb8` maps luminance, in stops below display white (1.0), to a
  colour ramp; luminance above 1 (clipped on screen) has a colour of its own and
  :data:`FALSE_COLOUR_LEGEND` says which colour means what.
- :func:`histogram` counts luminance or R, G, B in bins even in sRGB-encoded value
  (so mid-tones sit mid-axis, as in any photo tool), values above 1 in ``over``;
  :func:`log_heights` scales counts for drawing (a log axis, so a few pixels show).

Lookup tables of :data:`LUT_SIZE` + 1 entries over linear [0, 1] keep each of these a
few milliseconds at 800×800; the sRGB encoding agrees with
:func:`renderer.color.to_srgb8` to one 8-bit level.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from renderer.color import linear_to_srgb, to_srgb8

__all__ = [
    "CLIPPED_COLOUR",
    "FALSE_COLOUR_LEGEND",
    "FALSE_COLOUR_RANGE",
    "Histogram",
    "LUMA",
    "display_rgb8",
    "expose",
    "false_colour_rgb8",
    "histogram",
    "log_heights",
    "luminance",
]

#: Rec. 709 / sRGB luminance weights of linear R, G, B.
LUMA = np.array([0.2126, 0.7152, 0.0722], np.float32)
#: Linear [0, 1] is sampled at LUT_SIZE + 1 points by the lookup tables.
LUT_SIZE = 65536
#: The false-colour ramp spans luminance 2**lo … 2**hi (stops; 0 = display white, 1.0).
FALSE_COLOUR_RANGE = (-8.0, 0.0)
#: Ramp anchors: (stops, sRGB colour). Mid grey (0.18, about -2.5 stops) is green.
_RAMP = (
    (-8.0, (48, 18, 59)),      # deep indigo: the darkest shown tones
    (-6.0, (62, 98, 224)),     # blue
    (-4.0, (35, 180, 230)),    # cyan
    (-2.47, (70, 220, 90)),    # green: 18 % grey
    (-1.0, (235, 225, 45)),    # yellow
    (-0.3, (250, 135, 25)),    # orange
    (0.0, (205, 30, 20)),      # red: display white
)
#: Luminance above 1: clipped on screen.
CLIPPED_COLOUR = (255, 70, 255)
#: Luminance 0 (no light at all, e.g. a black background).
BLACK_COLOUR = (0, 0, 0)
#: What the legend shows, brightest first: (label, sRGB colour).
FALSE_COLOUR_LEGEND = (
    ("> 1 clipped", CLIPPED_COLOUR),
    ("1 white", _RAMP[6][1]),
    ("1/2", _RAMP[4][1]),
    ("0.18 mid grey", _RAMP[3][1]),
    ("1/16", _RAMP[2][1]),
    ("1/64", _RAMP[1][1]),
    ("≤ 1/256", _RAMP[0][1]),
    ("0 black", BLACK_COLOUR),
)

_SRGB8_LUT = to_srgb8(np.arange(LUT_SIZE + 1, dtype=np.float64) / LUT_SIZE)
_SRGB_LUT = linear_to_srgb(np.arange(LUT_SIZE + 1, dtype=np.float64) / LUT_SIZE)


def _false_colour_lut() -> np.ndarray:
    """The ramp colour of each LUT entry of linear luminance (evenly in stops)."""
    lo, hi = FALSE_COLOUR_RANGE
    y = np.arange(LUT_SIZE + 1, dtype=np.float64) / LUT_SIZE
    with np.errstate(divide="ignore"):
        stops = np.clip(np.log2(y), lo, hi)
    xs = [s for s, _ in _RAMP]
    return np.stack([np.interp(stops, xs, [c[k] for _, c in _RAMP]) for k in range(3)],
                    axis=-1).round().astype(np.uint8)


_FALSE_COLOUR_LUT = _false_colour_lut()


def _lut_index(x: np.ndarray) -> np.ndarray:
    """Nearest LUT entry of linear values (clipped to [0, 1], NaN as 0) as int32."""
    i = np.fmax(x, np.float32(0.0))  # fmax / fmin: NaN becomes 0, never an index
    np.fmin(i, np.float32(1.0), out=i)
    i *= np.float32(LUT_SIZE)
    i += np.float32(0.5)
    return i.astype(np.int32)


def _image(rgb) -> np.ndarray:
    a = np.asarray(rgb, dtype=np.float32)
    if a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"expected an H×W×3 image, found shape {a.shape}")
    return a


def expose(rgb: np.ndarray, stops: float) -> np.ndarray:
    """Linear radiance times ``2**stops`` (a new float32 array; +1 doubles, -1 halves).

    Parameters
    ----------
    rgb : numpy.ndarray
        Linear H×W×3 image.
    stops : float
        Exposure change in photographic stops.
    """
    a = _image(rgb)
    return a * np.float32(2.0 ** float(stops))


def luminance(rgb: np.ndarray) -> np.ndarray:
    """Linear luminance Y = 0.2126 R + 0.7152 G + 0.0722 B (float32 H×W)."""
    return _image(rgb) @ LUMA


def false_colour_rgb8(rgb: np.ndarray) -> np.ndarray:
    """Luminance mapped to the false-colour ramp: uint8 H×W×3 sRGB.

    Luminance Y in ``2**lo … 1`` (:data:`FALSE_COLOUR_RANGE`) follows the ramp evenly in
    stops (log2 Y); below ``2**lo`` is the ramp's first colour, exactly 0 is black,
    and above 1 (what the screen clips) is :data:`CLIPPED_COLOUR`.
    """
    y = luminance(rgb)
    out = np.take(_FALSE_COLOUR_LUT, _lut_index(y), axis=0)  # take: 5× a fancy index
    out[y > 1.0] = CLIPPED_COLOUR
    out[y <= 0.0] = BLACK_COLOUR
    return out


def display_rgb8(rgb: np.ndarray, stops: float = 0.0, false_colour: bool = False) -> np.ndarray:
    """What the render panel shows for a linear image: uint8 H×W×3, C-contiguous.

    The image is exposed by ``stops`` first; then either sRGB-encoded (values above 1
    clip to white, as on screen) or, with ``false_colour``, mapped by
    :func:`false_colour_rgb8`.
    """
    x = expose(rgb, stops) if stops else _image(rgb)
    if false_colour:
        return np.ascontiguousarray(false_colour_rgb8(x))
    return np.take(_SRGB8_LUT, _lut_index(x))


@dataclass(frozen=True)
class Histogram:
    """Pixel counts of a linear image.

    Attributes
    ----------
    counts : numpy.ndarray
        int64 (channels, bins): how many values fall in each bin. Bin ``k`` holds
        linear values ``v`` in [0, 1] whose sRGB encoding is in ``[k, k + 1) / bins``
        (values below 0 in bin 0; 1.0 in the last bin).
    over : numpy.ndarray
        int64 (channels,): values above 1 (clipped on screen), not in ``counts``.
    channels : tuple of str
        ``("Y",)`` for luminance or ``("R", "G", "B")``.
    """

    counts: np.ndarray
    over: np.ndarray
    channels: tuple[str, ...]

    @property
    def bins(self) -> int:
        return int(self.counts.shape[1])


def histogram(rgb: np.ndarray, bins: int = 64, mode: str = "luminance") -> Histogram:
    """Count the values of a linear image in ``bins`` bins even in sRGB-encoded value.

    Parameters
    ----------
    rgb : numpy.ndarray
        Linear H×W×3 image (as shown: exposure applied by the caller).
    bins : int
        Number of bins over [0, 1].
    mode : {"luminance", "rgb"}
        One channel of luminance, or R, G and B.
    """
    if bins < 1:
        raise ValueError(f"expected at least 1 bin, found {bins}")
    a = _image(rgb)
    if mode == "luminance":
        planes, names = [luminance(a)], ("Y",)
    elif mode == "rgb":
        planes, names = [a[:, :, k] for k in range(3)], ("R", "G", "B")
    else:
        raise ValueError(f"expected mode 'luminance' or 'rgb', found {mode!r}")
    bin_lut = np.minimum((_SRGB_LUT * bins).astype(np.int32), bins - 1)
    counts = np.empty((len(planes), bins), np.int64)
    over = np.empty(len(planes), np.int64)
    for k, v in enumerate(planes):
        # Values above 1 land in the last bin with 1.0: count them and take them out.
        over[k] = int(np.count_nonzero(v > 1.0))
        counts[k] = np.bincount(np.take(bin_lut, _lut_index(v)).ravel(), minlength=bins)
        counts[k, -1] -= over[k]
    return Histogram(counts, over, names)


def log_heights(counts: np.ndarray) -> np.ndarray:
    """Bar heights in [0, 1] on a log scale: log(1 + n) / log(1 + max n) (0 for 0)."""
    c = np.asarray(counts, dtype=np.float64)
    top = float(c.max()) if c.size else 0.0
    if top <= 0.0:
        return np.zeros_like(c)
    return np.log1p(c) / np.log1p(top)
