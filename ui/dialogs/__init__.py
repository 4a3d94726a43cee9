"""The studio's dialogs: Save Image, Export Preset, Export Mesh, Render turntable / sweep.

The batch dialogs (Dask, the renderer) load on first access (PEP 562), so the main
window comes up without them.
"""

from .export_mesh import ExportMeshDialog
from .export_preset import ExportPresetDialog
from .save_image import FORMATS, ImageExport, SaveImageDialog

_LAZY = {
    "BatchDialog": "batch_dialog", "open_batch_dialog": "batch_dialog",
    "start_batch": "batch_dialog", "BatchDoneDialog": "batch_job", "BatchJob": "batch_job",
    "BatchRequest": "batch_job", "SweepDialog": "sweep", "TurntableDialog": "turntable",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["FORMATS", "BatchDialog", "BatchDoneDialog", "BatchJob", "BatchRequest",
           "ExportMeshDialog", "ExportPresetDialog", "ImageExport", "SaveImageDialog",
           "SweepDialog", "TurntableDialog", "open_batch_dialog", "start_batch"]
