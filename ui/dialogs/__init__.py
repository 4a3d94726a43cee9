"""The studio's dialogs: Save Image, Export Preset."""

from .export_preset import ExportPresetDialog
from .save_image import FORMATS, ImageExport, SaveImageDialog

__all__ = ["FORMATS", "ExportPresetDialog", "ImageExport", "SaveImageDialog"]
