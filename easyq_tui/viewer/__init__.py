"""The 3D viewer: the options of a question side by side in the browser (viser)."""

from easyq_tui.viewer.server import Viewer, host_warning

__all__ = ["Viewer", "host_warning"]
