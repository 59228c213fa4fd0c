"""The shell's history: created 0600, and a history that cannot be kept is one warning line, with
the shell working on without it (`arosctl shell` on a pty, as a person types at it)."""

from __future__ import annotations

import os
import stat

import pytest
from test_shell import Terminal

WARNING = "arosctl: warning: shell history off: cannot use"


def shell_with_history(tmp_path, history) -> Terminal:
    os.environ["AROSCTL_TEST_HISTORY"] = str(history)
    term = Terminal("shell", "--port", "sim://", cols=120, rows=40)
    if not term.wait_for("]>", timeout=30):
        term.close()
        raise AssertionError(f"no prompt:\n{term.text()}")
    return term


def first_command_runs_and_exit_is_clean(term: Terminal) -> str:
    try:
        term.type("get battery_v\r")
        assert term.wait_for("battery_v = ", timeout=30), term.text()
        term.type("get x_mm\r")  # a second prompt: nothing in between asks for Enter
        assert term.wait_for("x_mm = ", timeout=30), term.text()
        screen = term.text()
        term.type("exit\r")
    finally:
        code = term.close()
    assert code == 0, screen
    assert "Traceback" not in screen and "Press ENTER" not in screen, screen
    return screen


@pytest.mark.parametrize("where", ["a directory", "under a file"])
def test_a_history_that_cannot_be_kept_is_one_warning_and_the_shell_works(tmp_path, where):
    if where == "a directory":
        history = tmp_path / "histdir"
        history.mkdir()
    else:
        (tmp_path / "plainfile").write_text("not a directory\n")
        history = tmp_path / "plainfile" / "history"
    screen = first_command_runs_and_exit_is_clean(shell_with_history(tmp_path, history))
    assert screen.count(WARNING) == 1, screen
    why = "Is a directory" if where == "a directory" else "Not a directory"
    unwrapped = "".join(line.rstrip() for line in screen.split("\n")).replace(" ", "")
    assert f"{history}:{why}".replace(" ", "") in unwrapped, screen


def test_the_history_file_is_created_private(tmp_path):
    history = tmp_path / "state" / "history"
    screen = first_command_runs_and_exit_is_clean(shell_with_history(tmp_path, history))
    assert WARNING not in screen
    assert stat.S_IMODE(history.stat().st_mode) == 0o600
    assert history.read_text().count("get battery_v") == 1 and "get x_mm" in history.read_text()
