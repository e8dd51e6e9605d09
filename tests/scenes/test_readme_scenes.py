"""The README's scene table names each scene's features exactly as the scenes do."""

from __future__ import annotations

from pathlib import Path

import pytest

from easyq_tui import scenes

README = Path(__file__).resolve().parents[2] / "README.md"


def scene_rows() -> dict[str, list[str]]:
    """Scene name -> the features its row of "## The scenes" lists."""
    section = README.read_text().split("## The scenes", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[0].startswith("`"):
            rows[cells[0].split("`")[1]] = [f.strip() for f in cells[2].split(",")]
    return rows


@pytest.mark.parametrize("name", scenes.names())
def test_readme_lists_the_true_feature_names(name: str) -> None:
    rows = scene_rows()
    assert rows[name] == list(scenes.load(name).feature_names)
    assert rows["lds"] and len(rows) == len(scenes.names())
