"""The Qt studio: main window, PyVista preview, render panel, docks, dialogs, render worker.

The only layer that imports PySide6, pyvista and pyvistaqt. Start it with
``crystal-studio`` (see :func:`ui.app.run`).
"""
