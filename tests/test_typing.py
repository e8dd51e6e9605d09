"""The modules listed in pyproject.toml ([tool.mypy] files) are clean under `mypy --strict`."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORE = {"easyq_tui/vocab.py", "easyq_tui/learner.py", "easyq_tui/session", "easyq_tui/engine.py"}


def _config() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"]


def test_the_strict_list_holds_the_core_and_exists() -> None:
    config = _config()
    assert config["strict"] is True
    files = config["files"]
    assert CORE <= set(files), sorted(CORE - set(files))
    assert all((ROOT / f).exists() for f in files), [f for f in files if not (ROOT / f).exists()]


def test_mypy_strict_is_clean_on_the_listed_modules() -> None:
    # `mypy` with no arguments reads [tool.mypy]: strict, and the files listed there.
    out = subprocess.run(
        [sys.executable, "-m", "mypy", "--no-error-summary"],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
