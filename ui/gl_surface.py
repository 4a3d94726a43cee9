"""Give a top-level window an OpenGL surface before a QOpenGLWidget joins it.

Qt composites a window that holds a QOpenGLWidget (pyvistaqt's interactor is one)
through OpenGL; a window made without one is *re-created* the moment the first
QOpenGLWidget is parented into it: the native window is destroyed and made again,
and the screen shows black where the window was until the GUI thread paints it
again. When that happens while VTK starts up and renders its first frame (seconds on
a loaded machine), the studio goes black for seconds. :func:`prepare_window` does
the switch at once, while the window is still idle (before or right after its first
paint), with a hidden 1×1 QOpenGLWidget, and with the surface format VTK needs
installed first (see pyvistaqt's ``rwi`` module: the format must be the process
default before the window that hosts the interactor is made).
"""

from __future__ import annotations

from PySide6.QtGui import QSurfaceFormat
from PySide6.QtWidgets import QWidget


def vtk_format() -> QSurfaceFormat:
    """The default surface format pyvistaqt installs (desktop OpenGL 3.2 core)."""
    fmt = QSurfaceFormat()
    fmt.setRenderableType(QSurfaceFormat.RenderableType.OpenGL)
    fmt.setProfile(QSurfaceFormat.OpenGLContextProfile.CoreProfile)
    fmt.setVersion(3, 2)
    fmt.setSwapBehavior(QSurfaceFormat.SwapBehavior.DoubleBuffer)
    for set_size, bits in (("setRedBufferSize", 8), ("setGreenBufferSize", 8),
                           ("setBlueBufferSize", 8), ("setAlphaBufferSize", 8),
                           ("setDepthBufferSize", 8), ("setStencilBufferSize", 0)):
        getattr(fmt, set_size)(bits)
    fmt.setSamples(0)
    return fmt


def _suitable(fmt: QSurfaceFormat) -> bool:
    return (fmt.renderableType() == QSurfaceFormat.RenderableType.OpenGL
            and fmt.profile() == QSurfaceFormat.OpenGLContextProfile.CoreProfile
            and (fmt.majorVersion(), fmt.minorVersion()) >= (3, 2))


def prepare_window(window: QWidget) -> QWidget:
    """Switch ``window`` to OpenGL composition now (idempotent); returns the hidden
    widget that holds it there (kept as a child of the window)."""
    held = window.findChild(QWidget, "glSurfaceHolder")
    if held is not None:
        return held
    from PySide6.QtOpenGLWidgets import QOpenGLWidget

    if not _suitable(QSurfaceFormat.defaultFormat()):
        QSurfaceFormat.setDefaultFormat(vtk_format())
    holder = QOpenGLWidget(window)
    holder.setObjectName("glSurfaceHolder")
    holder.setGeometry(0, 0, 1, 1)
    holder.hide()
    return holder
