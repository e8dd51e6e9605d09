"""easyq: learn what a person wants by asking them easy questions.

An implementation of Biyik et al., "Asking Easy Questions: A User-Friendly Approach to
Active Reward Learning" (CoRL 2019). The root package imports nothing heavy on purpose,
so `easyq --help` and the headless commands start fast: the Python API (docs/api.md),
`Learner`, `Question` and `load_trajectories`, is imported from `easyq_tui.api` on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

if TYPE_CHECKING:
    from easyq_tui.api import Learner, Question, load_trajectories

__all__ = ["Learner", "Question", "__version__", "load_trajectories"]

_API = ("Learner", "Question", "load_trajectories")


def __getattr__(name: str) -> Any:
    # PEP 562: numpy and the learner load only when the API is first used.
    if name in _API:
        from easyq_tui import api

        return getattr(api, name)
    raise AttributeError(f"module 'easyq_tui' has no attribute {name!r}")
