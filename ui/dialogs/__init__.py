"""The studio's dialogs: Save Image, Export Preset, Export Mesh, Render turntable / sweep."""

from .batch_dialog import BatchDialog, open_batch_dialog, start_batch
from .batch_job import BatchDoneDialog, BatchJob, BatchRequest
from .export_mesh import ExportMeshDialog
from .export_preset import ExportPresetDialog
from .save_image import FORMATS, ImageExport, SaveImageDialog
from .sweep import SweepDialog
from .turntable import TurntableDialog

__all__ = ["FORMATS", "BatchDialog", "BatchDoneDialog", "BatchJob", "BatchRequest",
           "ExportMeshDialog", "ExportPresetDialog", "ImageExport", "SaveImageDialog",
           "SweepDialog", "TurntableDialog", "open_batch_dialog", "start_batch"]
