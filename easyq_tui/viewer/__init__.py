"""The 3D viewer: the options of a question side by side in the browser (viser).

Modules by concern: server (the `Viewer` facade and its lifecycle), network and inbound (who
may connect, what a browser may send), tracks (a scene staged: colours, framing, rollouts
turned into tracks), geometry and nodes (MuJoCo geoms -> viser nodes), panel (the side
panel's question, buttons and feature text), playback (the animation clock).
"""

from easyq_tui.viewer.network import host_warning
from easyq_tui.viewer.server import Viewer

__all__ = ["Viewer", "host_warning"]
