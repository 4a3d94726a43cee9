"""The error raised for a bad batch spec or output folder."""

from __future__ import annotations

from ..errors import CrystalStudioError


class BatchError(CrystalStudioError):
    """A batch spec that does not validate, or a batch that cannot run.

    The message names the spec file and the JSON path in it (``sweep.grid``),
    like every :class:`~crystal_studio.errors.CrystalStudioError`.
    """
