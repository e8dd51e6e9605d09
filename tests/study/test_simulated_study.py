"""H4 through the real engine: simulated participants find information-gain questions easier.

Each simulated participant answers from the choice model with a true w, and rates a question
as easy in proportion to how different the two options are to them (|w·ψ|); they cannot tell
the options apart below |w·ψ| = 0.3. Volume removal asks near-indistinguishable pairs (paper
Sec. 4), so the analysis must find the easiness difference that the paper reports.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from easyq_tui import analyze, study
from easyq_tui.engine import LoopSession

pytestmark = pytest.mark.slow


def _participant(path: Path, k: int) -> None:
    rng = np.random.default_rng(100 + k)
    config = study.study_config("driver", 10, rng, pool_size=100, n_samples=40)
    session = LoopSession.create(config, path)
    study.update_meta(session, participant=f"sim{k}", seed=k)
    w = rng.normal(size=session.scene.d)
    w /= np.linalg.norm(w)
    while (q := session.next_question()) is not None:
        x = float(w @ (q.features_a - q.features_b))
        session.answer("A" if rng.random() < 1 / (1 + np.exp(-x)) else "B", 1.0)
        study.record_items(session, int(np.clip(1 + round(2 * abs(x)), 1, 7)), abs(x) > 0.3)
    session.finish("study complete")


def test_simulated_participants_find_information_gain_questions_easier(tmp_path: Path) -> None:
    for k in range(4):
        _participant(tmp_path / f"sim{k}.json", k)
    (r,) = analyze.analyse(analyze.collect([tmp_path])[0])
    assert r.participants == r.finished == 4
    assert r.easy["information"].n == r.easy["volume"].n == 20
    assert r.easy["information"].mean > r.easy["volume"].mean
    assert r.easy_test.p < 0.05
    assert r.cannot_tell["information"].mean < r.cannot_tell["volume"].mean
