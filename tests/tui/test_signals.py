"""SIGTERM / SIGHUP to the installed `easyq run` in a real terminal (tmux): the terminal comes back.

The default action of both signals killed the process inside the app's alternate screen, with
the terminal left in raw mode (issue 14.10).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest

from tests.tui.test_terminal import TINY_FLAGS, Terminal, answers_on_disk, easyq_command, terminal

pytestmark = [pytest.mark.tmux, pytest.mark.slow]
__all__ = ["terminal"]  # the fixture, imported for this module's tests


def easyq_pid(term: Terminal) -> int:
    """The easyq process under the pane's shell (`env` execs into it)."""
    shell = term.pid()
    for _ in range(100):
        done = subprocess.run(["pgrep", "-P", str(shell)], capture_output=True, text=True)
        if done.stdout.strip():
            return int(done.stdout.split()[0])
        time.sleep(0.05)
    raise AssertionError("no easyq process under the pane's shell")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_signal_quits_and_restores_the_terminal(terminal: Terminal, easyq_env, sessions_dir,
                                                  sig) -> None:
    path = sessions_dir / "signalled.json"
    command = easyq_command(easyq_env, "run", *TINY_FLAGS, "--session", str(path))
    # After easyq: its exit code, and whether the terminal is back in canonical (cooked) mode.
    terminal.start(f"{command}; echo easyq exited $?; stty -a | grep -o -- '-*icanon'; sleep 60")
    terminal.wait_question(1)
    terminal.keys("2")
    terminal.wait_question(2)
    assert terminal.tmux("display-message", "-p", "-t", "easyq", "#{alternate_on}").strip() == "1"
    os.kill(easyq_pid(terminal), sig)
    code = int(terminal.wait_for(r"easyq exited (\d+)").group(1))
    assert code == 128 + sig
    screen = terminal.wait_for(r"(?m)^-?icanon$").string
    assert re.search(r"(?m)^icanon$", screen), screen  # not "-icanon": cooked mode again
    assert terminal.tmux("display-message", "-p", "-t", "easyq", "#{alternate_on}").strip() == "0"
    assert "Question 2" not in screen  # the app's frame is gone with its alternate screen
    assert "1 answer saved in" in screen
    assert answers_on_disk(path) == ["B"]


def test_the_process_ends_when_its_terminal_is_gone(terminal: Terminal, easyq_env,
                                                    sessions_dir) -> None:
    # The tmux server killed (as an ssh connection dropped): the pane's processes get SIGHUP
    # with no terminal left to restore, and Textual's shutdown blocked writing to it, so
    # `easyq run` stayed for ever (a benchmark left a dozen of them running).
    from easyq_tui.tui.app import EXIT_STUCK_S

    path = sessions_dir / "orphan.json"
    command = easyq_command(easyq_env, "run", *TINY_FLAGS, "--session", str(path))
    terminal.start(f"{command}; sleep 60")  # the shell stays: easyq is its child
    terminal.wait_question(1)
    terminal.keys("1")
    terminal.wait_question(2)
    pid = easyq_pid(terminal)
    terminal.close()

    def running() -> bool:  # a zombie has ended, only not yet been reaped by its parent
        try:
            return "State:\tZ" not in Path(f"/proc/{pid}/status").read_text()
        except OSError:
            return False

    deadline = time.monotonic() + EXIT_STUCK_S + 15
    while running() and time.monotonic() < deadline:
        time.sleep(0.2)
    stayed = running()
    if stayed:
        os.kill(pid, signal.SIGKILL)
    assert not stayed, "easyq run outlived its terminal"
    assert answers_on_disk(path) == ["A"]
