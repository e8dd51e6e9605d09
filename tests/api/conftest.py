"""Fixtures of the API and recorded-trajectories tests: a small LDS pool written as a file."""

from __future__ import annotations

from pathlib import Path

import pytest

from easyq_tui import scenes, trajectories

LDS = dict(scene="lds", size=30, seed=3)
"""The built-in pool the exported file holds (LDS simulates in milliseconds)."""


@pytest.fixture(scope="session")
def lds_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """LDS's pool of 30 (seed 3) with poses and the MJCF path, as `export-trajectories` writes it."""
    out = tmp_path_factory.mktemp("recorded") / "lds.npz"
    trajectories.export(scenes.load(LDS["scene"]), LDS["size"], LDS["seed"], out)
    return out
