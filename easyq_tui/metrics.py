"""Metrics of the simulations (paper Sec. 7.2): alignment m and wrong answers."""

from __future__ import annotations

import numpy as np

from easyq_tui.errors import EasyqError

_CODES = {"A": 0, "B": 1, "equal": 2}


def alignment(true_w: np.ndarray, samples: np.ndarray) -> float:
    """m = (1/M) sum_{w' in samples} w . w' / (|w| |w'|), in [-1, 1].

    Args:
        true_w: (d,) the true reward weights.
        samples: (M, d) posterior samples (a zero sample counts as cosine 0).

    Returns:
        The mean cosine similarity.
    """
    w = np.asarray(true_w, dtype=float)
    s = np.atleast_2d(np.asarray(samples, dtype=float))
    norms = np.linalg.norm(s, axis=1) * np.linalg.norm(w)
    cos = np.divide(s @ w, norms, out=np.zeros(len(s)), where=norms > 0)
    return float(cos.mean())


def is_wrong(true_w: np.ndarray, psi: np.ndarray, answer: int | str) -> bool:
    """Whether an answer picks the trajectory of lower true reward ("equal" is never wrong).

    Args:
        true_w: (d,) the true reward weights.
        psi: (d,) Phi(A) - Phi(B) of the query.
        answer: 0 / "A", 1 / "B" or 2 / "equal".

    Returns:
        True for A when R(A) < R(B), or B when R(B) < R(A); ties are not wrong.
    """
    code = _CODES.get(answer, answer) if isinstance(answer, str) else int(answer)
    if code not in (0, 1, 2):
        raise EasyqError(f"unknown answer {answer!r} (A, B or equal)")
    x = float(np.dot(np.asarray(true_w, dtype=float), np.asarray(psi, dtype=float)))
    if code == 0:
        return x < 0
    if code == 1:
        return x > 0
    return False
