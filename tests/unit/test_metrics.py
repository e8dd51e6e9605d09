"""Alignment m and wrong answers (paper Sec. 7.2)."""

from __future__ import annotations

import numpy as np
import pytest

from easyq_tui.errors import EasyqError
from easyq_tui.metrics import alignment, is_wrong


def test_alignment() -> None:
    w = np.array([0.6, 0.8, 0.0])
    assert alignment(w, np.array([w * 0.3, w])) == pytest.approx(1.0)
    assert alignment(w, -w[None, :]) == pytest.approx(-1.0)
    assert alignment(w, np.array([[0.8, -0.6, 0.0], [0.0, 0.0, 0.5]])) == pytest.approx(0.0)
    assert alignment(w, np.array([w, [0.0, 0.0, 0.0]])) == pytest.approx(0.5)


def test_is_wrong() -> None:
    w = np.array([1.0, 0.0])
    better_a = np.array([0.5, 3.0])           # R(A) - R(B) = 0.5 > 0
    assert not is_wrong(w, better_a, 0)
    assert is_wrong(w, better_a, 1)
    assert is_wrong(w, -better_a, "A")
    assert not is_wrong(w, -better_a, "B")
    for psi in (better_a, -better_a, np.zeros(2)):
        assert not is_wrong(w, psi, 2)
        assert not is_wrong(w, psi, "equal")
    with pytest.raises(EasyqError):
        is_wrong(w, better_a, "maybe")
