"""What the screens and the app need of the session, the viewer and each other, as Protocols.

The screens are typed against these instead of `Any`: `engine.LoopSession` satisfies
`SessionView` (and the snapshot tests' fixed session does too), `viewer.Viewer` satisfies
`ViewerFacade`, and `app.EasyqApp` satisfies `AppView`, so no screen imports the app module.
Only names are imported here (under TYPE_CHECKING): importing this module is free.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from easyq_tui.engine import Belief, Question, SessionConfig
    from easyq_tui.posterior import Samples
    from easyq_tui.rollout import Rollout
    from easyq_tui.session import QueryRecord
    from easyq_tui.vocab import AnswerWord, Method


class SceneView(Protocol):
    """The scene as the screens use it: names and units of the features, and rollouts."""

    @property
    def name(self) -> str: ...

    @property
    def feature_names(self) -> tuple[str, ...]: ...

    @property
    def feature_units(self) -> tuple[str, ...]: ...

    def raw_from_normalised(self, features: np.ndarray) -> np.ndarray:
        """(..., d) normalised features -> the raw ones, in `feature_units`."""
        ...

    def rollout(self, u: np.ndarray, fps: float = 30.0) -> Rollout:
        """The viewer's poses of one trajectory's (z,) controls."""
        ...


class PoolView(Protocol):
    """The pool of trajectories: its (N, d) normalised features and (N, z) controls."""

    @property
    def features(self) -> np.ndarray: ...

    @property
    def controls(self) -> np.ndarray: ...


class SessionView(Protocol):
    """What the run, replay and finish screens need of an `engine.LoopSession`.

    The calls that compute or save (`next_question`, `answer`, `undo`, `finish`,
    `best_index`, `rollout`) are only made from workers, never on the event loop.
    """

    search_progress: Callable[[int, int], None] | None
    """Called with (pairs done, pairs in all) while the next question is searched for."""

    @property
    def config(self) -> SessionConfig: ...

    @property
    def scene(self) -> SceneView: ...

    @property
    def pool(self) -> PoolView: ...

    @property
    def path(self) -> Path: ...

    @property
    def records(self) -> Sequence[QueryRecord]: ...

    @property
    def samples(self) -> Mapping[Method, Samples]: ...

    @property
    def finished(self) -> bool: ...

    @property
    def stop_reason(self) -> str | None: ...

    def next_question(self) -> Question | None: ...

    def close(self) -> bool:
        """Release the file (deleted if nothing was recorded); True if deleted."""
        ...

    @property
    def question_ready(self) -> bool:
        """Whether `next_question` returns at once (computed already, or none left)."""
        ...

    def look_ahead(self) -> None:
        """Start computing each answer's update and next question in the background."""
        ...

    def answer(self, answer: str | Sequence[int], seconds: float) -> QueryRecord:
        """A pair's word ("A", "B", "equal"), or K > 2 options' positions from most preferred."""
        ...

    def skip(self, seconds: float) -> QueryRecord:
        """The person cannot tell: the question is recorded as skipped."""
        ...

    def undo(self) -> QueryRecord | None: ...

    def annotate_last(self, **extra: Any) -> None: ...

    def finish(self, reason: str) -> None: ...

    def belief(self, learner: str | None = None) -> Belief: ...

    def belief_after(self, k: int) -> Belief: ...

    def belief_before(self, k: int) -> Belief: ...

    def best_index(self, learner: str | None = None) -> int: ...

    def rollout(self, index: int) -> Rollout: ...


class ViewerFacade(Protocol):
    """The public methods of `viewer.Viewer` the app calls (it alone talks to the viewer)."""

    @property
    def host(self) -> str: ...

    @property
    def port(self) -> int: ...

    def start(self) -> str: ...

    def stop(self) -> None: ...

    def show_pair(self, a: Rollout, b: Rollout, *, title: str, weak: bool,
                  features: tuple[np.ndarray, np.ndarray] | None = None,
                  probs: Mapping[AnswerWord, float] | None = None,
                  focus: int | None = None,
                  controls: Sequence[np.ndarray] | None = None) -> None: ...

    def show_options(self, trajectories: Sequence[Rollout], *, title: str,
                     labels: Sequence[str] | None = None, weak: bool = False,
                     features: Sequence[np.ndarray] | np.ndarray | None = None,
                     weights: np.ndarray | None = None,
                     probs: Mapping[Any, float] | Sequence[float] | None = None,
                     focus: int | None = None,
                     controls: Sequence[np.ndarray] | None = None) -> None: ...

    def show_single(self, r: Rollout, *, title: str) -> None: ...

    def replay(self) -> None: ...

    def set_answer_handler(self, handler: Callable[[str], None] | None) -> None: ...

    def set_status(self, text: str) -> None: ...


@runtime_checkable
class AppView(Protocol):
    """What a screen reads of the app; to change anything it posts a message instead."""

    viewer_url: str | None
    """The 3D viewer's address once it runs (a reactive: screens watch it)."""
    network_warning: str | None
    """The "visible on the network" line, or None (a reactive)."""
    debounce: float
    """Seconds during which the study's screens ignore keys after asking something new."""

    @property
    def has_viewer(self) -> bool:
        """Whether a 3D viewer is (or is being) started."""
        ...
