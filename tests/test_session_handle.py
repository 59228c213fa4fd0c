"""The CLI's commands reach a robot through one explicit `SessionHandle` handed to `main`, not
through context variables or module globals: a line run from another thread (as a server's client
thread would) still uses its batch's robot, and what one invocation closed is not said by the next."""

from __future__ import annotations

import ast
import json
import threading

from arosctl.cli.main import main
from arosctl.cli.session import interrupted_line
from arosctl.cli.session_handle import SessionHandle
from arosctl.runtime.connect import ConnectSettings, start_robot
from conftest import ROOT

CLI = ROOT / "arosctl" / "cli"


def context_variables(path) -> list[int]:
    """Each use of the name `ContextVar`, or import of `contextvars`, in `path` (its position)."""
    tree = ast.parse(path.read_text())
    names = [n.id for n in ast.walk(tree) if isinstance(n, ast.Name)]
    names += [n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)]
    names += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    names += [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    return [i for i, name in enumerate(names) if name in ("ContextVar", "contextvars")]


def test_no_session_state_lives_in_a_context_variable_or_a_module_list():
    found = {p.name: lines for p in sorted(CLI.glob("*.py")) if (lines := context_variables(p))}
    assert not found, found
    session = ast.parse((CLI / "session.py").read_text())
    module_level = [n for n in session.body if isinstance(n, ast.Assign | ast.AnnAssign)]
    mutable = [ast.unparse(n) for n in module_level if isinstance(n.value, ast.List | ast.Dict | ast.Set | ast.Call)]
    assert not mutable, mutable


def test_a_line_run_from_another_thread_uses_the_handles_robot(capsys):
    # No --port: without the handle's robot, the line would auto-detect a port of its own.
    codes: list[int] = []
    with start_robot(ConnectSettings(port="sim://"), lambda _m: None) as robot:
        handle = SessionHandle.over(robot)
        worker = threading.Thread(target=lambda: codes.append(main(["status", "--json"], handle=handle)),
                                  name="arosctl-test-line")
        worker.start()
        worker.join(timeout=60)
        sips = robot.sip_count
    assert codes == [0], capsys.readouterr().err
    (line,) = capsys.readouterr().out.splitlines()
    assert json.loads(line)["battery_v"] > 0 and sips > 0


def test_what_one_invocation_closed_is_not_said_by_the_next(capsys):
    first = SessionHandle()
    assert main(["status", "--port", "sim://", "--json", "-q"], handle=first) == 0
    assert first.closed == ["the robot was stopped and the session closed"]
    later = SessionHandle()
    assert main(["decode", "FA FB 03 00 00 00"], handle=later) == 0
    assert interrupted_line(KeyboardInterrupt(), later) == "arosctl: interrupted (SIGINT); no robot session was open"
    assert interrupted_line(KeyboardInterrupt(), first) == \
        "arosctl: interrupted (SIGINT); the robot was stopped and the session closed"


def test_a_disconnected_shells_handle_refuses_to_open_a_port(capsys):
    assert main(["status", "--port", "sim://"], handle=SessionHandle(offline=True)) == 2
    assert "not connected (use 'connect [PORT]')" in capsys.readouterr().err


def test_a_checks_handle_runs_a_line_up_to_where_it_would_connect(capsys):
    checking = SessionHandle(checking=True)
    assert main(["drive", "--distance", "100"], handle=checking) == 0  # no port: none was looked for
    assert checking.closed == []  # nothing was opened
    assert main(["drive", "--distance", "nan"], handle=checking) == 2


def test_each_thread_says_the_place_of_its_own_lines(capsys):
    """A batch's error lines name the batch's line; a line run by another thread at the same time
    names its own place, never the batch's (the place is the running thread's, not the process's)."""
    import threading

    from arosctl.cli.boundary import error, place

    inside, other_done = threading.Event(), threading.Event()

    def other() -> None:
        inside.wait(5)
        with place("client.txt:7: "):
            error("from the other thread")
        error("outside any place")
        other_done.set()

    t = threading.Thread(target=other, name="arosctl-test-place")
    t.start()
    with place("script.txt:3: "):
        inside.set()
        assert other_done.wait(5)
        error("from the batch")
    t.join(5)
    err = capsys.readouterr().err.splitlines()
    assert err == ["arosctl: error: client.txt:7: from the other thread", "arosctl: error: outside any place",
                   "arosctl: error: script.txt:3: from the batch"]
