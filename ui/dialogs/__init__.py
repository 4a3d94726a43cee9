"""The studio's dialogs: Save Image, Export Preset, Export Mesh."""

from .export_mesh import ExportMeshDialog
from .export_preset import ExportPresetDialog
from .save_image import FORMATS, ImageExport, SaveImageDialog

__all__ = ["FORMATS", "ExportMeshDialog", "ExportPresetDialog", "ImageExport",
           "SaveImageDialog"]
