"""The user study of the paper (Sec. 7.3, H4 and H5), headless: everything but the screens.

A participant answers ``n`` strict questions, half chosen by volume removal and half by
information gain, in a random interleaved order saved with their session; each method learns
only from its own questions (one posterior per method in `LoopSession`). After every answer two
items are asked (`EASY_ITEM`, `DISTINGUISH_ITEM`). At the end, where trajectory optimisation is
tractable, one trajectory optimised for each method's learned reward is shown as A and B on random
sides and rated on `FINAL_ITEM`; `prefers_information` undoes the sides so 7 always means
"prefers the information-gain trajectory".

The study writes into the session through `LoopSession.annotate_last` (per question: ``easy``,
``distinguish``, ``items_seconds``) and `LoopSession.set_meta` (``study`` dict: participant,
seed, feature ranking, the final pair and its rating). `easyq_tui.analyze` reads those keys back.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from easyq_tui.errors import EasyqError

if TYPE_CHECKING:  # pragma: no cover - types only
    from easyq_tui.engine import LoopSession, SessionConfig
    from easyq_tui.scenes.base import Scene

#: The two methods the study compares, in the paper's order (the baseline first).
STUDY_METHODS: tuple[str, str] = ("volume", "information")
DEFAULT_QUESTIONS = 30
#: The 7-point item asked after every answer (7 = agree, 1 = disagree).
EASY_ITEM = "It was easy to choose between the trajectories that the robot showed me."
#: The Yes/No item asked after every answer.
DISTINGUISH_ITEM = "Can you tell the difference between the options presented?"
#: The final 7-point item over the two optimised trajectories (7 = agree).
FINAL_ITEM = "Trajectory A better aligns with my preferences than trajectory B."
LIKERT_LABELS = {1: "disagree", 4: "neutral", 7: "agree"}
NEUTRAL = 4
#: Final optimisation is tractable when the control vector is this short (the paper excluded
#: Fetch, z = 57, "to avoid prohibitive trajectory optimization").
MAX_FINAL_CONTROLS = 20
#: Meta key under which the study keeps its session-level data.
META_KEY = "study"


def participant_seed(participant: str, scene: str) -> int:
    """A reproducible seed for one participant in one scene (schedule and sides).

    Args:
        participant: the participant's id as typed by the experimenter.
        scene: the scene name.

    Returns:
        A 63-bit integer that changes with either argument.
    """
    digest = hashlib.sha256(f"easyq-study\0{scene}\0{participant}".encode()).digest()
    return int.from_bytes(digest[:8], "big") >> 1


def make_schedule(n_questions: int, rng: np.random.Generator) -> tuple[str, ...]:
    """The blind interleaving: which method asks question k.

    Args:
        n_questions: total questions; even, half per method.
        rng: the participant's generator.

    Returns:
        (n_questions,) method names, each of `STUDY_METHODS` exactly n_questions / 2 times.

    Raises:
        EasyqError: an odd or non-positive number of questions.
    """
    if n_questions < 2 or n_questions % 2:
        raise EasyqError(
            f"--questions must be an even number >= 2 (half volume removal, half information "
            f"gain), got {n_questions}"
        )
    half = n_questions // 2
    order = np.array([STUDY_METHODS[0]] * half + [STUDY_METHODS[1]] * half)
    return tuple(str(m) for m in rng.permutation(order))


def check_participant(participant: str) -> str:
    """A participant id: non-empty, printable, at most 64 characters, no path separators."""
    pid = participant.strip()
    if not pid or len(pid) > 64 or not pid.isprintable() or any(c in pid for c in "/\\"):
        raise EasyqError(
            f"participant id {participant!r} must be 1-64 printable characters without '/'"
        )
    return pid


def study_config(
    scene: str,
    n_questions: int,
    rng: np.random.Generator,
    *,
    pool_size: int = 1000,
    n_samples: int = 100,
    trajectories: str | None = None,
) -> SessionConfig:
    """The engine configuration of one participant's study session.

    The pool seed stays the engine default so that every participant sees the same pool; only
    the schedule (and later the sides) depend on the participant.

    Args:
        scene: the scene name.
        n_questions: questions in total (even).
        rng: the participant's generator (draws the schedule).
        pool_size: trajectories in the pool.
        n_samples: posterior samples M per method.
        trajectories: recorded trajectories asked about instead (scene "recorded").

    Returns:
        A `SessionConfig` with strict questions, both methods and the saved schedule.
    """
    from easyq_tui.engine import SessionConfig

    return SessionConfig(
        scene=scene,
        methods=STUDY_METHODS,
        query_type="strict",
        schedule=make_schedule(n_questions, rng),
        max_questions=n_questions,
        mode="study",
        pool_size=pool_size,
        n_samples=n_samples,
        trajectories=trajectories,
    )


def check_likert(value: Any) -> int:
    """A 7-point answer as an int in 1..7; anything else is an EasyqError."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not 1 <= value <= 7:
        raise EasyqError(f"a 7-point answer must be an integer 1-7, got {value!r}")
    return int(value)


def check_yes_no(value: Any) -> bool:
    """A Yes/No answer as a bool."""
    if not isinstance(value, bool | np.bool_):
        raise EasyqError(f"a Yes/No answer must be true or false, got {value!r}")
    return bool(value)


def prefers_information(rating: int, side_a: str) -> int:
    """Undo the random sides of the final rating: 7 = "prefers information gain".

    The item says "A better aligns with my preferences than B" (7 = agree). When the
    information-gain trajectory was shown as B, agreeing means preferring volume removal, so the
    scale is mirrored about the neutral 4.

    Args:
        rating: the participant's answer, 1..7.
        side_a: the method whose trajectory was shown as A.

    Returns:
        The rating on the "prefers information gain" scale, 1..7.
    """
    rating = check_likert(rating)
    if side_a == "information":
        return rating
    if side_a == "volume":
        return 2 * NEUTRAL - rating
    raise EasyqError(f"unknown method {side_a!r} on side A (expected volume or information)")


def assign_sides(rng: np.random.Generator) -> dict[str, str]:
    """Random sides for the final pair: ``{"A": method, "B": other method}``."""
    a = STUDY_METHODS[int(rng.integers(2))]
    b = STUDY_METHODS[1 - STUDY_METHODS.index(a)]
    return {"A": a, "B": b}


def final_is_tractable(scene: Scene) -> bool:
    """Whether the final optimised pair is asked in this scene (Driver, Tosser, LDS: yes)."""
    return getattr(scene, "controllable", True) and scene.z <= MAX_FINAL_CONTROLS


@dataclass(frozen=True)
class OptimisedTrajectory:
    """One trajectory optimised for a learned reward w·Φ.

    Attributes:
        method: the learner whose reward it maximises.
        w: (d,) the reward weights (the posterior mean of that learner).
        pool_index: the pool trajectory it started from (the best in the pool under w).
        pool_reward: w·Φ of that pool trajectory.
        controls: (z,) the refined controls, inside the scene's bounds.
        reward: w·Φ(controls) >= pool_reward.
        evaluations: simulations spent refining.
    """

    method: str
    w: np.ndarray
    pool_index: int
    pool_reward: float
    controls: np.ndarray
    reward: float
    evaluations: int

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (lists, floats)."""
        return {
            "method": self.method,
            "w": [float(x) for x in self.w],
            "pool_index": int(self.pool_index),
            "pool_reward": float(self.pool_reward),
            "controls": [float(x) for x in self.controls],
            "reward": float(self.reward),
            "evaluations": int(self.evaluations),
        }


def optimise_trajectory(
    features_fn: Callable[[np.ndarray], np.ndarray],
    lower: np.ndarray,
    upper: np.ndarray,
    pool_controls: np.ndarray,
    pool_features: np.ndarray,
    w: np.ndarray,
    *,
    method: str = "",
    max_evaluations: int = 400,
    starts: int = 1,
) -> OptimisedTrajectory:
    """The best pool trajectory under w·Φ, then refined over the controls within bounds.

    Powell's method is used because features come from a simulation (max, min and contact make
    them non-smooth, so finite-difference gradients mislead); the best point ever evaluated is
    kept, so the result is never worse than the pool's best.

    Args:
        features_fn: (n, z) controls -> (n, d) normalised features (e.g. `Scene.features`).
        lower: (z,) control lower bounds.
        upper: (z,) control upper bounds.
        pool_controls: (N, z) the pool's controls.
        pool_features: (N, d) the pool's normalised features.
        w: (d,) reward weights.
        method: a label kept with the result.
        max_evaluations: the simulation budget of the refinement, split over the starts.
        starts: refine from the top `starts` pool trajectories and keep the best.

    Returns:
        The `OptimisedTrajectory`.
    """
    from scipy.optimize import minimize

    w = np.asarray(w, dtype=float)
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    pool_rewards = pool_features @ w
    order = np.argsort(-pool_rewards, kind="stable")[: max(1, starts)]
    best = {"u": pool_controls[order[0]].astype(float), "r": float(pool_rewards[order[0]])}
    count = [0]

    def negative_reward(u: np.ndarray) -> float:
        u = np.clip(u, lower, upper)
        count[0] += 1
        r = float(features_fn(u[None, :])[0] @ w)
        if r > best["r"]:
            best["u"], best["r"] = u.copy(), r
        return -r

    budget = max(1, max_evaluations // len(order))
    for k in order:
        if max_evaluations <= 0:
            break
        minimize(
            negative_reward,
            pool_controls[k].astype(float),
            method="Powell",
            bounds=list(zip(lower, upper, strict=True)),
            options={"maxfev": budget, "xtol": 1e-3, "ftol": 1e-6},
        )
    return OptimisedTrajectory(
        method=method,
        w=w,
        pool_index=int(order[0]),
        pool_reward=float(pool_rewards[order[0]]),
        controls=np.clip(best["u"], lower, upper),
        reward=best["r"],
        evaluations=count[0],
    )


# --- the study driver over a LoopSession -------------------------------------------------------


def study_meta(session: LoopSession) -> dict[str, Any]:
    """The study's session-level dict (empty when not set yet)."""
    return dict(session.meta.get(META_KEY) or {})


def update_meta(session: LoopSession, **values: Any) -> None:
    """Merge `values` into the study dict of the session meta, and save."""
    meta = study_meta(session)
    meta.update(values)
    session.set_meta(**{META_KEY: meta})


def record_items(
    session: LoopSession, easy: int, distinguish: bool, seconds: float | None = None
) -> None:
    """Store the two per-question items on the last answered question, and save."""
    extra: dict[str, Any] = {"easy": check_likert(easy), "distinguish": check_yes_no(distinguish)}
    if seconds is not None:
        extra["items_seconds"] = round(float(seconds), 3)
    session.annotate_last(**extra)


def pending_items(session: LoopSession) -> bool:
    """Whether the last answered question still lacks its two items (resume lands there)."""
    if not session.records:
        return False
    extra = session.records[-1].extra
    return extra.get("easy") is None or extra.get("distinguish") is None


@dataclass(frozen=True)
class StudyStep:
    """Where a study session stands: what the participant must do next.

    ``kind`` is one of "ranking", "question", "items", "final", "done".
    """

    kind: str


def next_step(session: LoopSession, *, ranking: bool = True) -> StudyStep:
    """The next thing to ask, from what the session holds (so resume continues exactly).

    Args:
        session: the study session.
        ranking: whether the optional feature-ranking step is part of this study.

    Returns:
        The `StudyStep`.
    """
    meta = study_meta(session)
    if ranking and "feature_ranking" not in meta and not session.records:
        return StudyStep("ranking")
    if pending_items(session):
        return StudyStep("items")
    if not session.finished and not session.exhausted:
        return StudyStep("question")
    final = meta.get("final")
    if final is None or (final.get("rating") is None and final.get("skipped") is None):
        return StudyStep("final")
    return StudyStep("done")


def prepare_final(
    session: LoopSession,
    *,
    max_evaluations: int = 400,
    starts: int = 3,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Optimise one trajectory per method's learned reward and fix the random sides; saves.

    Idempotent: a session that already holds its final pair (resumed) gets it back unchanged,
    so a participant never sees the sides swap.

    Args:
        session: a study session whose questions are all answered.
        max_evaluations: simulation budget per method for the refinement.
        starts: refine from this many of the best pool trajectories (Tosser's features are
            piecewise flat, so one start often stalls: 3 starts found 0.05-1.2 more reward).
        progress: called with a short status line before each optimisation.

    Returns:
        The ``final`` dict stored in the meta: ``sides`` {"A": method, "B": method},
        ``trajectories`` {method: OptimisedTrajectory.to_json()}, ``rating`` None.
    """
    meta = study_meta(session)
    if meta.get("final") is not None:
        return meta["final"]
    scene, pool = session.scene, session.pool
    trajectories = {}
    for method in STUDY_METHODS:
        if progress is not None:
            progress(f"optimising a trajectory for what you taught ({len(trajectories) + 1}/2)")
        w = np.asarray(session.belief(method).mean, dtype=float)
        trajectories[method] = optimise_trajectory(
            scene.features,
            scene.lower,
            scene.upper,
            pool.controls,
            pool.features,
            w,
            method=method,
            max_evaluations=max_evaluations,
            starts=starts,
        ).to_json()
    rng = np.random.default_rng([int(meta.get("seed", 0)), 1])
    final = {"sides": assign_sides(rng), "trajectories": trajectories, "rating": None}
    update_meta(session, final=final)
    return final


def skip_final(session: LoopSession, reason: str) -> None:
    """Record that the final pair is not asked (e.g. Fetch: optimisation intractable); saves."""
    update_meta(session, final={"skipped": reason, "rating": None})


def record_final(session: LoopSession, rating: int, seconds: float | None = None) -> int:
    """Store the final rating with its undone value, finish the session; returns the undone value."""
    meta = study_meta(session)
    final = dict(meta.get("final") or {})
    if "sides" not in final:
        raise EasyqError("the final pair was not prepared")
    final["rating"] = check_likert(rating)
    final["prefers_information"] = prefers_information(final["rating"], final["sides"]["A"])
    final["seconds"] = None if seconds is None else round(float(seconds), 3)
    final["answered_at"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    update_meta(session, final=final)
    return final["prefers_information"]


def final_controls(final: dict[str, Any], side: str) -> np.ndarray:
    """(z,) the controls of the trajectory shown on `side` ("A" or "B")."""
    return np.asarray(final["trajectories"][final["sides"][side]]["controls"], dtype=float)


def ranking_order(feature_names: Sequence[str], ranking: Sequence[int]) -> list[str]:
    """The feature names in the participant's order (most important first).

    Raises:
        EasyqError: `ranking` is not a permutation of the feature indices.
    """
    if sorted(int(i) for i in ranking) != list(range(len(feature_names))):
        raise EasyqError(f"a ranking must order every feature once, got {list(ranking)}")
    return [feature_names[int(i)] for i in ranking]
