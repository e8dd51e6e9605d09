"""The Python API is typed: docs/api.md's examples type-check with mypy as a user's code would."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from tests.api.test_docs import ROOT, python_blocks


def test_the_documented_use_type_checks(tmp_path: Path) -> None:
    blocks = python_blocks(ROOT / "docs" / "api.md")
    files = []
    for k, block in enumerate(blocks):
        path = tmp_path / f"example{k}.py"
        # reveal_type: the names a user touches have real types, not Any
        path.write_text(block + "\nreveal_type(learner.next_question())\n"
                        "reveal_type(learner.weights())\n")
        files.append(str(path))
    out = subprocess.run(
        [sys.executable, "-m", "mypy", "--follow-imports=silent", "--no-error-summary",
         "--cache-dir", str(tmp_path / "cache"), *files],
        capture_output=True, text=True, cwd=ROOT)
    notes = [line for line in out.stdout.splitlines() if "Revealed type" in line]
    errors = [line for line in out.stdout.splitlines() if ": error:" in line]
    assert not errors, out.stdout
    assert len(notes) == 2 * len(blocks)
    assert all('"easyq_tui.api.Question"' in n for n in notes[::2]), notes
    assert all("ndarray" in n for n in notes[1::2]), notes
