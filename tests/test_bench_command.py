"""`easyq bench` finds its suites in the checkout, and says so in one line when there is none."""

from __future__ import annotations

from pathlib import Path

import pytest

from easyq_tui import cli
from easyq_tui.commands import bench
from easyq_tui.errors import EasyqError


def test_the_suites_are_imported_from_the_checkout_next_to_the_package() -> None:
    module = bench.load_suite("sessions")
    assert Path(module.__file__).resolve() == bench.checkout_root() / "benchmarks" / "sessions.py"
    assert callable(module.run)
    for name in bench.SUITES:  # every suite `--suite` offers exists
        assert (bench.checkout_root() / "benchmarks" / f"{name}.py").is_file(), name


def test_without_a_checkout_the_command_is_a_one_line_error_with_exit_2(
    tmp_path, monkeypatch, capsys
) -> None:
    with pytest.raises(EasyqError, match="source checkout"):
        bench.load_suite("sessions", root=tmp_path)
    monkeypatch.setattr(bench, "checkout_root", lambda: tmp_path)  # an installed wheel
    assert cli.main(["bench", "--suite", "sessions", "--quick"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("easyq bench: error: ") and "Traceback" not in err
