"""The scene registry: `names()`, `load(name)` and the default scene.

Each scene is an MJCF file in `scenes/` plus a scene module here (dm_control's pairing). The
registry maps a name to the class that builds it; `load` caches one instance per name, so the
compiled model and the divisors are read once per process.
"""

from __future__ import annotations

import importlib
from functools import cache

from easyq_tui.errors import SceneError
from easyq_tui.scenes.base import Scene

DEFAULT_SCENE = "driver"

# name -> "module:Class"; modules import lazily, so loading LDS never compiles Fetch.
SCENES: dict[str, str] = {
    "lds": "easyq_tui.scenes.lds:LDS",
    "driver": "easyq_tui.scenes.driver:Driver",
    "tosser": "easyq_tui.scenes.tosser:Tosser",
    "fetch": "easyq_tui.scenes.fetch:Fetch",
}

UNKNOWN_SCENE = "unknown scene {name!r} (choose from {choices})"


def names() -> tuple[str, ...]:
    """The scene names, in the paper's order."""
    return tuple(SCENES)


@cache
def load(name: str) -> Scene:
    """The scene called `name` (one shared instance per process).

    Raises:
        SceneError: `name` is not a registered scene.
    """
    if name not in SCENES:
        raise SceneError(UNKNOWN_SCENE.format(name=name, choices=", ".join(SCENES)))
    module, cls = SCENES[name].split(":")
    return getattr(importlib.import_module(module), cls)()


__all__ = ["DEFAULT_SCENE", "SCENES", "Scene", "UNKNOWN_SCENE", "load", "names"]
