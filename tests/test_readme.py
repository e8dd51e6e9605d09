"""The README holds exactly the two Quickstart commands, and .ci/run runs the second."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def quickstart_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    return [line[4:] for line in section.splitlines() if re.match(r"^    \S", line)]


def test_quickstart_has_two_commands() -> None:
    commands = quickstart_commands()
    assert len(commands) == 2
    assert commands[0].endswith("easyq run")
    assert "[test]" in commands[1] and "pytest" in commands[1]


def test_ci_runs_the_readme_test_command() -> None:
    import subprocess

    script = (ROOT / ".ci" / "run").read_text()
    line = next(line for line in script.splitlines() if line.startswith("cmd="))
    found = subprocess.run(
        ["bash", "-c", f"cd {ROOT}; {line}; printf %s \"$cmd\""], capture_output=True, text=True
    ).stdout
    assert found == quickstart_commands()[1]
