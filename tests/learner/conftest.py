"""`--mutant PATH`: the learner's tests check they run against that copy of the package."""

from __future__ import annotations

from pathlib import Path


def pytest_addoption(parser) -> None:
    parser.addoption("--mutant", default=None, help="the package copy these tests must import")


def pytest_configure(config) -> None:
    mutant = config.getoption("--mutant")
    if mutant is None:
        return
    import easyq_tui

    here = Path(easyq_tui.__file__).resolve().parent
    if here == Path(mutant).resolve():
        (here.parent / "under-test").write_text(str(here))
