"""Start the studio: ``crystal-studio`` (no subcommand) or ``crystal-studio open PATH``."""

from __future__ import annotations

import sys
import time


def run(path: str | None = None, argv: list[str] | None = None) -> int:
    """Open the main window on ``path`` (a scene, mesh or preset; default preset if None)."""
    t0 = time.perf_counter()
    from PySide6.QtWidgets import QApplication

    app = QApplication.instance() or QApplication(argv if argv is not None else sys.argv[:1])
    app.setOrganizationName("crystal-studio")
    app.setApplicationName("Crystal Studio")
    from .edit_guard import install_edit_guard
    from .main_window import MainWindow

    install_edit_guard(app)  # before any widget: the wheel edits only a focused field

    win = MainWindow(path)
    win.show_initial()  # its last geometry, else maximised
    win.log.log("info", f"window shown {time.perf_counter() - t0:.2f} s after start")
    return app.exec()


if __name__ == "__main__":
    raise SystemExit(run(sys.argv[1] if len(sys.argv) > 1 else None))
