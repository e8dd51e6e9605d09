"""Fixtures of the TUI tests: a tiny LDS pool (40 trajectories, seed 0) and session factories."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest

from easyq_tui.engine import LoopSession, SessionConfig
from tests.tui.helpers import TINY


@pytest.fixture(scope="session", autouse=True)
def tiny_pool() -> None:
    """Build the tiny pool once (cached in the test-wide EASYQ_CACHE_DIR)."""
    from easyq_tui.pool import load_pool

    load_pool(TINY["scene"], TINY["pool_size"], TINY["seed"])


@pytest.fixture
def sessions_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A private sessions folder (EASYQ_SESSIONS_DIR) for one test."""
    folder = tmp_path / "sessions"
    folder.mkdir()
    monkeypatch.setenv("EASYQ_SESSIONS_DIR", str(folder))
    return folder


@pytest.fixture
def new_session(sessions_dir: Path) -> Callable[..., LoopSession]:
    """A factory of new tiny sessions: new_session(query_type="strict", ...)."""
    counter = iter(range(1000))

    def make(**overrides: object) -> LoopSession:
        config = SessionConfig(**{**TINY, **overrides})  # type: ignore[arg-type]
        return LoopSession.create(config, sessions_dir / f"s{next(counter)}.json")

    return make


@pytest.fixture
def easyq_env(sessions_dir: Path) -> dict[str, str]:
    """The environment of an `easyq` subprocess: this test's cache and sessions folders."""
    env = dict(os.environ)
    env["EASYQ_SESSIONS_DIR"] = str(sessions_dir)
    return env
