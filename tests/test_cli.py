"""The `easyq` command line: help, and one-line errors with exit code 2."""

from __future__ import annotations

import subprocess
import sys

import pytest

from easyq_tui.cli import COMMANDS, main


def test_help_lists_every_command(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for name in COMMANDS:
        assert name in out


def test_unknown_command_is_one_line_exit_2() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "easyq_tui", "nosuch"], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1
    assert "Traceback" not in proc.stderr


def test_broken_pipe_is_quiet() -> None:
    proc = subprocess.run(
        f"{sys.executable} -m easyq_tui --help | head -c 10 >/dev/null; "
        f"{sys.executable} -m easyq_tui pool --help | true",
        shell=True, capture_output=True, text=True,
    )
    assert "Traceback" not in proc.stderr


def test_simulate_in_process_leaves_ctrl_c_alone(tmp_path) -> None:
    import signal

    before = signal.getsignal(signal.SIGINT)
    main(["simulate", "--scene", "lds", "--methods", "random", "--query-type", "strict",
          "--users", "1", "--queries", "2", "--pool", "10", "--samples", "10", "--workers", "0",
          "--out", str(tmp_path / "out")])
    assert signal.getsignal(signal.SIGINT) is before
