"""The learning core never imports the UI (harlequin's rule): each module in a clean subprocess."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest


def _core() -> list[str]:
    """The source modules of pyproject's "does not import the UI" contract (one list, not two)."""
    doc = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    for contract in doc["tool"]["importlinter"]["contracts"]:
        if "textual" in contract.get("forbidden_modules", ()) and \
                "viser" in contract["forbidden_modules"]:
            return list(contract["source_modules"])
    raise AssertionError("pyproject.toml has no contract forbidding textual and viser")


CORE = _core()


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
