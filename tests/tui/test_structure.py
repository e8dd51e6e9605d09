"""The TUI's shape: screens talk to the app by messages, never by importing it."""

from __future__ import annotations

import ast
from pathlib import Path

import easyq_tui.tui.screens as screens


def imported_modules(path: Path) -> set[str]:
    """Every module a source file imports (absolute names), at any depth of its code."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def test_no_screen_imports_the_app_module() -> None:
    files = sorted(Path(screens.__file__).parent.glob("*.py"))
    assert len(files) >= 9  # the run's, the replay's, the finish's and the study's screens
    for path in files:
        imported = imported_modules(path)
        assert not any(name == "easyq_tui.tui.app" or name.startswith("easyq_tui.tui.app.")
                       for name in imported), path.name
