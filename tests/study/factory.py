"""Write study session files in the real session schema (no pool, no sampler) for analysis tests.

The files go through `easyq_tui.session.save`, so `easyq analyze` reads exactly what
`easyq study` writes; only the answers and items are chosen by the test.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from easyq_tui import session as store
from easyq_tui.engine import SessionConfig
from easyq_tui.study import META_KEY, STUDY_METHODS
from easyq_tui.vocab import Answer, Method


def _posterior(d: int) -> store.Posterior:
    return store.Posterior(w=np.full((2, d), 0.1).tolist())


def write_study_session(
    path: Path,
    *,
    scene: str,
    participant: str,
    methods: Sequence[str],
    easy: Sequence[int],
    distinguish: Sequence[bool],
    final: dict | None = None,
    d: int = 4,
) -> Path:
    """One participant's study session file.

    Args:
        path: where to write it.
        scene: the scene name.
        participant: the participant id.
        methods: (n,) the method behind each answered question.
        easy: (n,) 7-point easiness answers (None leaves the items unanswered).
        distinguish: (n,) Yes/No answers.
        final: the ``final`` dict of the study meta (sides, rating), or None.
        d: feature dimension.
    """
    n = len(methods)
    config = SessionConfig(scene=scene, methods=STUDY_METHODS, query_type="strict",
                           schedule=tuple(methods), max_questions=n, mode="study", pool_size=100)
    rng_state = store.RngState.of(np.random.Generator(np.random.PCG64(0)).bit_generator.state)
    record = store.SessionRecord(
        config=config,
        pool=store.PoolInfo(scene=scene, size=100, seed=0, fingerprint="test"),
        rng=rng_state,
        prior={m: _posterior(d) for m in STUDY_METHODS},
    )
    for k, (m, e, t) in enumerate(zip(methods, easy, distinguish, strict=True)):
        extra = {} if e is None else {"easy": int(e), "distinguish": bool(t)}
        record.queries.append(store.QueryRecord(
            number=k + 1, learner=Method(m), method=Method(m), pair=(2 * k, 2 * k + 1),
            features_a=[0.0] * d, features_b=[1.0] * d, weak=False, info_gain=0.5, value=0.5,
            probs={"A": 0.5, "B": 0.5}, cost=0.1, stop_value=0.4, answer=Answer.A, seconds=2.0,
            timestamp=store.now(), posterior=_posterior(d), rng=rng_state, extra=extra,
        ))
    study = {"participant": participant, "seed": 1}
    if final is not None:
        study["final"] = final
    record.meta[META_KEY] = study
    store.save(record, path)
    return path


def write_cohort(
    folder: Path,
    *,
    scene: str,
    n_participants: int,
    rng: np.random.Generator,
    easy_mean: dict[str, float],
    cannot_tell: dict[str, float],
    preference: float | None,
    questions: int = 30,
) -> list[Path]:
    """A cohort whose answers come from known distributions.

    Args:
        folder: where the files go.
        scene: the scene name.
        n_participants: how many files.
        rng: the generator of the answers.
        easy_mean: method -> mean of the 7-point easiness (normal, sd 1.2, rounded, clipped).
        cannot_tell: method -> probability of answering No to "can you tell the difference".
        preference: mean of the undone final rating (7 = prefers IG), or None for no final step.
            The sides are random per participant and the stored rating is the raw one.
        questions: questions per participant (half per method).
    """
    paths = []
    for k in range(n_participants):
        methods = list(rng.permutation(list(STUDY_METHODS) * (questions // 2)))
        easy = [int(np.clip(np.rint(rng.normal(easy_mean[m], 1.2)), 1, 7)) for m in methods]
        tell = [bool(rng.random() >= cannot_tell[m]) for m in methods]
        final = None
        if preference is not None:
            undone = int(np.clip(np.rint(rng.normal(preference, 1.2)), 1, 7))
            side_a = STUDY_METHODS[int(rng.integers(2))]
            raw = undone if side_a == "information" else 8 - undone
            other = STUDY_METHODS[1 - STUDY_METHODS.index(side_a)]
            final = {"sides": {"A": side_a, "B": other}, "rating": raw}
        paths.append(write_study_session(
            folder / f"{scene}-p{k:02d}.json", scene=scene, participant=f"p{k:02d}",
            methods=methods, easy=easy, distinguish=tell, final=final,
        ))
    return paths
