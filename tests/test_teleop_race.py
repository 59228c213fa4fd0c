"""The shell's prompt and dashboard keep working after teleop, on a busy machine, however the keys
that leave it are timed."""

from __future__ import annotations

import os
import subprocess
import time

from test_shell import DOWN, ESC, LEFT, RIGHT, UP, Terminal

ROUNDS = 25

# How a round leaves teleop (the keys typed once the TELEOP screen is up; None: typed with the command).
# 'mark' stands for the text typed at the prompt afterwards: in the same write as the Esc it reaches
# the prompt as typeahead, from the teleop screen that read it.
WAYS = {
    "esc": ESC,  # then, the screen back, the mark
    "esc-with-text": ESC + "mark",  # typing straight on
    "esc-esc-with-text": ESC + ESC + "mark",  # a second Esc on the way out, then typing
    "arrows-esc": UP + UP + LEFT + RIGHT + DOWN + ESC,  # driving, then leaving
    "esc-before-screen": None,  # Esc typed with the command, before teleop has drawn anything
}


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
    ways = list(WAYS.items())
    try:
        assert term.wait_for("aros[p3dx-sh@sim]>", timeout=30), term.text()
        for i in range(ROUNDS):
            way, keys = ways[i % len(ways)]
            mark = f"# round {i} typed"  # a '#' after a stray Esc would be Alt-#: a comment line, entered at once
            term.type("\x0c")  # Ctrl-L: the prompt clears the screen, so every check below sees this round only
            assert wait_gone(term, "left teleop"), (i, way, "Ctrl-L did not redraw", term.report())
            if keys is None:
                term.type("teleop\r" + ESC)
            else:
                term.type("teleop\r")
                assert term.wait_for("TELEOP [", timeout=15), (i, way, term.report())
                term.type(keys.replace("mark", mark))
            assert term.wait_for("left teleop", timeout=15), (i, way, term.report())
            if "mark" not in (keys or ""):
                term.type(mark)
            assert term.wait_for(f"]> {mark}", timeout=15), (i, way, "typed text is not echoed", term.report())
            before = _header(term)
            assert wait_changed(term, before), (i, way, "the dashboard stopped updating", term.report())
            term.type("\r")
        term.type("exit\r")
    finally:
        for b in burners:
            b.kill()
            b.wait()
        code = term.close()
    assert code == 0
