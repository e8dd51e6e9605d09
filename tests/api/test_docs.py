"""docs/api.md's python blocks run as written (the README's API snippet and the whole example)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def python_blocks(path: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", path.read_text(), flags=re.S | re.M)


def test_docs_api_has_the_snippet_and_the_example() -> None:
    assert len(python_blocks(ROOT / "docs" / "api.md")) == 2


@pytest.mark.parametrize("k", [0, 1])
def test_a_docs_api_block_runs_verbatim(k: int, tmp_path: Path, monkeypatch, capsys) -> None:
    block = python_blocks(ROOT / "docs" / "api.md")[k]
    monkeypatch.chdir(tmp_path)
    exec(compile(block, f"docs/api.md block {k + 1}", "exec"), {"__name__": "__main__"})
    assert capsys.readouterr().out.strip()  # each prints what it learned


def test_the_readme_part_is_the_one_in_docs_api() -> None:
    """README-own-task.md (merged into the README's "Your own task") opens docs/api.md."""
    snippet = (ROOT / "README-own-task.md").read_text().split("-->\n\n", 1)[1]
    docs = (ROOT / "docs" / "api.md").read_text()
    part = docs.split("Python API -->\n", 1)[1].split("<!-- end of the README part -->", 1)[0]
    assert snippet.replace("[docs/api.md](docs/api.md)", "docs/api.md") == part
