"""The learning core never imports the UI (harlequin's rule): each module in a clean subprocess."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest

CORE = [
    "easyq_tui.choice_model", "easyq_tui.posterior", "easyq_tui.acquisition",
    "easyq_tui.stopping", "easyq_tui.metrics", "easyq_tui.scenes", "easyq_tui.pool",
    "easyq_tui.session", "easyq_tui.engine", "easyq_tui.users", "easyq_tui.simulate",
    "easyq_tui.trajectories", "easyq_tui.api",
]


@pytest.mark.parametrize("module", CORE)
def test_core_module_imports_no_ui(module: str) -> None:
    if importlib.util.find_spec(module) is None:
        pytest.fail(f"{module} does not exist")
    code = (
        f"import sys, {module}\n"
        "bad = sorted(m for m in ('textual', 'viser') if m in sys.modules)\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_import_linter_contracts_hold() -> None:
    out = subprocess.run(["lint-imports"], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout[-2000:]
