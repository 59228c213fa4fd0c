"""The shell's prompt and dashboard keep working after teleop, on a busy machine."""

from __future__ import annotations

import os
import subprocess
import time

from test_shell import ESC, Terminal

ROUNDS = 25


def _header(term: Terminal) -> str:
    return next((line for line in term.text().splitlines() if " age " in line), "")


def wait_changed(term: Terminal, old: str, timeout: float = 15.0) -> bool:
    """The dashboard's header (its SIP age) is redrawn: it differs from `old`."""
    end = time.monotonic() + timeout
    with term._lock:
        while _header(term) in ("", old):
            left = end - time.monotonic()
            if left <= 0:
                return False
            term._lock.wait(left)
        return True


def wait_gone(term: Terminal, needle: str, timeout: float = 15.0) -> bool:
    end = time.monotonic() + timeout
    with term._lock:
        while needle in "\n".join(term.screen.display):
            left = end - time.monotonic()
            if left <= 0:
                return False
            term._lock.wait(left)
        return True


def test_teleop_then_esc_many_times_under_load_leaves_a_live_prompt(tmp_path):
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    burners = [subprocess.Popen(["yes"], stdout=subprocess.DEVNULL) for _ in range(max(2, os.cpu_count() or 2))]
    term = Terminal("shell", "--port", "sim://", cols=120, rows=40)
    try:
        assert term.wait_for("aros[p3dx-sh@sim]>", timeout=30), term.text()
        for i in range(ROUNDS):
            term.type("\x0c")  # Ctrl-L: the prompt clears the screen, so every check below sees this round only
            assert wait_gone(term, "left teleop"), (i, "Ctrl-L did not redraw", term.text())
            term.type("teleop\r")
            assert term.wait_for("TELEOP [", timeout=15), (i, term.text())
            term.type(ESC)
            assert term.wait_for("left teleop", timeout=15), (i, term.text())
            mark = f"# round {i} typed"
            term.type(mark)
            assert term.wait_for(mark, timeout=15), (i, "typed text is not echoed", term.text())
            before = _header(term)
            assert wait_changed(term, before), (i, "the dashboard stopped updating", term.text())
            term.type("\r")
        term.type("exit\r")
    finally:
        for b in burners:
            b.kill()
            b.wait()
        code = term.close()
    assert code == 0
