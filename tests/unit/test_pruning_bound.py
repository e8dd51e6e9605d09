"""benchmarks/pruning.py's leaf-pair bound is an upper bound on every pair's information gain.

The study reports the fraction of pairs a branch-and-bound search would still score; an unsound
bound would make that fraction too small.
"""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.pruning import answer_entropy, leaves, person_floor, upper_bounds
from easyq_tui.acquisition import LN2, information_gain


@pytest.mark.parametrize("delta", [0.0, 1.0, 3.0])  # at 3 the weak H has a dip at x = 0
def test_the_leaf_pair_bound_holds_for_every_pair(delta: float) -> None:
    rng = np.random.default_rng(4)
    features = rng.standard_normal((60, 3))
    w = rng.standard_normal((40, 3)) * 0.8
    r = features @ w.T
    groups = leaves(r, 8)
    assert sorted(np.concatenate(groups).tolist()) == list(range(60))
    bound = upper_bounds(r, groups, delta)
    tight = []
    for a, ga in enumerate(groups):
        for b, gb in enumerate(groups):
            i, j = np.meshgrid(ga, gb, indexing="ij")
            keep = (i != j).ravel()
            psi = (features[i.ravel()] - features[j.ravel()])[keep]
            nats = information_gain(psi, w, delta) * LN2
            assert nats.max() <= bound[a, b] + 1e-9, (a, b)
            tight.append(bound[a, b] - nats.max())
    # and not vacuous (log 2 or log 3 everywhere): some leaf pairs are bounded within a quarter
    # of a bit of their best pair
    assert min(tight) < 0.25 * LN2


@pytest.mark.parametrize("delta", [0.0, 1.0, 3.0])
def test_the_person_floor_is_below_the_entropy_anywhere_in_the_interval(delta: float) -> None:
    rng = np.random.default_rng(5)
    lo = rng.uniform(-6, 2, 2000)
    hi = lo + rng.uniform(0, 6, 2000)
    floor = person_floor(lo, hi, delta)
    for t in np.linspace(0, 1, 21):
        assert np.all(floor <= answer_entropy(lo + t * (hi - lo), delta) + 1e-12)
    inside = (lo <= 0) & (hi >= 0)  # x = 0 itself
    assert np.all(floor[inside] <= answer_entropy(np.zeros(1), delta)[0] + 1e-12)
