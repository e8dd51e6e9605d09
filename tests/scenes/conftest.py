"""Shared fixtures of the scene tests: a fresh random sample per scene, computed once."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from easyq_tui import scenes

# Fresh-sample sizes: large for the numpy scenes, as large as the time budget allows for the
# MuJoCo ones. Tosser's "lands near a basket" is heavy-tailed (bootstrap SE of its std is 5% at
# n = 1000, 2.6% at 4000); Fetch costs ~70 ms of CPU per rollout.
FRESH_N = {"lds": 20000, "driver": 20000, "tosser": 4000, "fetch": 128}
FRESH_SEED = 777  # not the divisors' seed, so the sample is fresh


@cache
def fresh_features(name: str) -> np.ndarray:
    """(n, d) normalised features of a fresh uniform sample of the scene."""
    from easyq_tui.pool import raw_features

    scene = scenes.load(name)
    controls = scene.sample_controls(FRESH_N[name], np.random.default_rng(FRESH_SEED))
    return raw_features(scene, controls, workers=2) / scene.feature_std


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    """A private pool cache for the test."""
    monkeypatch.setenv("EASYQ_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"
