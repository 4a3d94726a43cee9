"""Frame: one image the progressive renderer yields, and the cancel token."""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np


class AOVs(Mapping):
    """The arbitrary output variables of a frame, computed on first access.

    ``depth`` comes straight from the visibility buffer; ``normal``, ``shadow``
    and ``object_id`` are computed together by ``compute`` the first time one
    of them is read, so renders nobody inspects do not pay for them.
    """

    KEYS = ("depth", "normal", "shadow", "object_id")

    def __init__(self, depth, compute: Callable[[], dict]):
        self._values = {"depth": depth}
        self._compute = compute
        self._lock = threading.Lock()

    def __getitem__(self, key):
        if key not in self.KEYS:
            raise KeyError(key)
        if key not in self._values:
            with self._lock:
                if self._compute is not None:
                    self._values.update(self._compute())
                    self._compute = None
        return self._values[key]

    def __iter__(self):
        return iter(self.KEYS)

    def __len__(self) -> int:
        return len(self.KEYS)


@dataclass
class Frame:
    """One progressive result.

    Attributes
    ----------
    rgb : numpy.ndarray
        float32 H×W×3, linear radiance, background composited.
    alpha : numpy.ndarray
        float32 H×W coverage of geometry in [0, 1].
    aovs : mapping of str to numpy.ndarray
        Empty for previews, else an :class:`AOVs`: ``depth`` (float32 H×W
        eye-space distance along the forward axis, inf on background),
        ``normal`` (float32 H×W×3 world shading normal, 0 on background),
        ``shadow`` (float32 H×W, 1 = lit, NaN on background) and ``object_id``
        (int32 H×W, -1 on background). Taken at pixel centres.
    pass_name : str
        ``"preview"`` (coarse, upsampled), ``"full"`` (one sample at pixel
        centres) or ``"aa"`` (accumulated anti-aliasing samples).
    samples, total_samples : int
        Samples per pixel accumulated so far, and the target.
    elapsed_ms : float
        Time this pass took.
    final : bool
        True for the last frame of a render.
    """

    rgb: np.ndarray
    alpha: np.ndarray
    aovs: Mapping = field(default_factory=dict)
    pass_name: str = "full"
    samples: int = 1
    total_samples: int = 1
    elapsed_ms: float = 0.0
    final: bool = False

    @property
    def height(self) -> int:
        return self.rgb.shape[0]

    @property
    def width(self) -> int:
        return self.rgb.shape[1]


def cancel_flag(cancel: CancelToken | np.ndarray | None) -> np.ndarray:
    """The uint8 flag array kernels poll: a token's, a given array, or a fresh unset one."""
    if cancel is None:
        return np.zeros(1, np.uint8)
    return cancel.flag if isinstance(cancel, CancelToken) else cancel


class CancelToken:
    """Thread-safe cancel flag, checked between waves and inside long kernels.

    The kernels poll ``flag[0]`` (a one-element uint8 array), so a cancel from
    another thread stops a running kernel within a tile or a row.
    """

    def __init__(self):
        self.flag = np.zeros(1, np.uint8)
        self._event = threading.Event()

    def cancel(self) -> None:
        """Ask the render to stop."""
        # Event first: whoever sees the kernels' flag set also sees ``cancelled``.
        self._event.set()
        self.flag[0] = 1

    @property
    def cancelled(self) -> bool:
        return self._event.is_set() or bool(self.flag[0])
