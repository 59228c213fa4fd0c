"""The shell's own words and its lines say and do what is true: which robot a line runs on, what
`connect` keeps, what `help` knows, what a dropped link leaves at the prompt."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import time

from test_shell import UP, Terminal, shell_at_prompt
from test_teleop_race import wait_gone
from test_trust import SimProcess, _shell, wires

from arosctl.protocol.commands import encode
from conftest import arosctl_exe
from peers import ScriptedRobot


def _closed_port() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"127.0.0.1:{s.getsockname()[1]}"


# ---- a line runs on the open session: options that would choose another are refused ----------


LINES_FOR_ANOTHER_SESSION = [
    ("status --port {other}", "--port"),
    ("status --json -p {other}", "--port"),
    ("drive --enable --vel 100 --for 1 --port {other}", "--port"),
    ("status --model p3at", "--model"),
    ("status --baud 115200", "--baud"),
    ("status --capture {tmp}/x.aroslog", "--capture"),
    ("status --profile lab", "--profile"),  # a profile the config file has (below)
]


def test_a_line_given_session_options_is_refused_not_run_on_the_open_robot(tmp_path):
    """`status --port B` in a shell on A printed A's SIP as if it were B's."""
    with SimProcess() as here, SimProcess() as other:
        cfg = tmp_path / "config.toml"
        cfg.write_text(f'[profiles.lab]\nport = "{other.port}"\n')
        for line, flag in LINES_FOR_ANOTHER_SESSION:
            r = subprocess.run([*arosctl_exe(), "shell", "--port", here.port],
                               input=line.format(other=other.port, tmp=tmp_path) + "\n", capture_output=True,
                               text=True, timeout=60, env={**os.environ, "AROSCTL_CONFIG": str(cfg)})
            assert r.returncode == 2, (line, r.stderr)
            assert f"arosctl: error: <stdin>:1: {flag} does not apply here: every line runs on the session " \
                   f"already open on tcp://{here.port}" in r.stderr.splitlines(), (line, r.stderr)
            assert r.stdout == "", line
        assert not (tmp_path / "x.aroslog").exists()
        assert other.clients() == []
        # The same line in a script is refused when the script is checked, before any port opens.
        script = tmp_path / "s.txt"
        script.write_text(f"status\nstatus --port {other.port}\n")
        r = subprocess.run([*arosctl_exe(), "run", str(script), "--port", here.port], capture_output=True,
                           text=True, timeout=60)
        assert r.returncode == 2 and r.stdout == "", r.stderr
        assert f"{script}:2: --port does not apply here" in r.stderr, r.stderr
        assert here.wait_log("client disconnected") and len(here.clients()) == len(LINES_FOR_ANOTHER_SESSION)
        assert other.clients() == []


def test_the_environments_port_is_no_line_option(monkeypatch):
    with SimProcess() as here:
        r = subprocess.run([*arosctl_exe(), "shell"], input="status --json\n", capture_output=True, text=True,
                           timeout=60, env={**os.environ, "AROSCTL_PORT": here.port})
        assert r.returncode == 0, r.stderr
        assert json.loads(r.stdout)["link"]["port"] == f"tcp://{here.port}"


# ---- connect: the robot it has is stopped, and kept until another answers ----------------------


def test_connect_to_a_port_that_does_not_answer_keeps_the_robot_stopped():
    with ScriptedRobot() as peer:
        r = _shell("-k", "--port", peer.port,
                   stdin=f"send VEL 100\nconnect {_closed_port()}\nstatus --json\n")
        assert r.returncode == 3, r.stderr  # the failed connect's code: the port refused
        said = r.stderr.splitlines()
        refused = next(i for i, line in enumerate(said) if line.startswith("arosctl: error: <stdin>:2: "))
        assert not any("disconnected" in line for line in said[:refused]), r.stderr
        assert json.loads(r.stdout.splitlines()[-1])["link"]["port"] == f"tcp://{peer.port}", r.stdout  # still it
        sent = [w for w in wires(peer) if w != encode("PULSE")]
        vel_100 = sent.index(encode("VEL", 100))
        assert encode("VEL", 0) in sent[vel_100:], sent  # stopped before the other port was tried
        assert sent[-1] == encode("CLOSE", 1)  # closed once, at the end


def test_connect_to_another_robot_moves_the_session_there():
    with ScriptedRobot() as first, SimProcess() as second:
        r = _shell("--port", first.port, stdin=f"connect {second.port}\nstatus --json\n")
        assert r.returncode == 0, r.stderr
        assert json.loads(r.stdout)["link"]["port"] == f"tcp://{second.port}"
        assert first.wait_until(lambda p: wires(p)[-1] == encode("CLOSE", 1), timeout=10)
        assert "arosctl: disconnected (the session closed; it never moved the robot)" in r.stderr.splitlines()


def test_connect_again_to_the_same_robot_closes_first():
    """A robot takes one client: reconnecting to it must end this session before it opens the next."""
    with SimProcess() as sim:
        r = _shell("--port", sim.port, stdin=f"connect 127.0.0.1:{sim.port.rsplit(':', 1)[1]}\nconnect\nsync\n")
        assert r.returncode == 0, r.stderr
        assert "busy" not in r.stderr
        assert sim.wait_log("client disconnected") and len(sim.clients()) == 3


# ---- help, get, view ------------------------------------------------------------------------------


def test_help_knows_the_shells_own_words():
    r = subprocess.run([*arosctl_exe(), "shell", "-k", "--offline"], capture_output=True, text=True, timeout=60,
                       input="help teleop\nhelp connect\nhelp exit\nhelp nosuch\nhelp status\n",
                       env={**os.environ, "COLUMNS": "60"})
    assert r.returncode == 2, r.stderr
    own = r.stdout[:r.stdout.index("Usage: arosctl status")].splitlines()
    assert all(len(line) < 60 for line in own), own  # wrapped to the terminal, between words
    lines: list[str] = []
    for line in own:
        if line.startswith("    ") and lines:
            lines[-1] += " " + line.strip()
        else:
            lines.append(line)
    assert lines[0].startswith("teleop [--ros] [--latched]: ") and "Esc" in lines[0]
    assert lines[1].startswith("connect [PORT]: ") and "kept" in lines[1]
    assert lines[2].startswith("exit [CODE]: ")
    assert "Usage: arosctl status" in r.stdout  # a command's own --help
    assert r.stderr.splitlines()[0] == "arosctl: error: <stdin>:4: no such command 'nosuch'", r.stderr


def test_help_breaks_its_lists_between_items_never_inside_one():
    """`view` ended one line and its views began the next; `help` and `[WORD|COMMAND]` likewise."""
    r = subprocess.run([*arosctl_exe(), "shell", "--offline"], capture_output=True, text=True, timeout=60,
                       input="help\n", env={**os.environ, "COLUMNS": "80"})
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert all(len(line) <= 80 for line in lines), lines
    words = " ".join(line[13:] for line in lines[:lines.index(next(x for x in lines if x.startswith("commands:")))])
    for item in words.split(", "):
        assert any(item.strip() in line for line in lines), (item, lines)  # each item whole, on one line
    assert any("view all|position|" in line for line in lines), lines


def test_get_while_disconnected_names_its_line():
    r = _shell("-k", "--offline", stdin="get\nget x_mm\n")
    assert r.returncode == 2
    assert r.stderr.splitlines() == ["arosctl: error: <stdin>:1: not connected (use 'connect [PORT]')",
                                     "arosctl: error: <stdin>:2: not connected (use 'connect [PORT]')"]


def test_the_chosen_view_is_kept_across_connect(tmp_path):
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    term = Terminal("shell", "--offline", cols=120, rows=40)
    try:
        assert term.wait_for("aros[disconnected]>", timeout=30), term.text()
        term.type("view config\r")
        term.type("connect sim://\r")
        assert term.wait_for("aros[p3dx-sh@sim]>", timeout=30), term.text()
        assert term.wait_for("transveltop", timeout=15), term.text()  # the config view, chosen before
        term.type("disconnect\r")
        assert term.wait_for("aros[disconnected]>", timeout=15), term.text()
        term.type("connect sim://p3at-sh\r")
        assert term.wait_for("aros[p3at-sh@sim]>", timeout=30), term.text()
        assert term.wait_for("transveltop", timeout=15), term.text()
        term.type("exit\r")
    finally:
        code = term.close()
    assert code == 0


# ---- a link lost under teleop: the keys still coming were teleop's ---------------------------------


def test_arrows_still_held_when_teleop_loses_the_link_do_not_reach_the_prompt(tmp_path):
    """A held arrow went on into the prompt and browsed the history there: `teleop`, or a `drive`
    line, one Enter from running again."""
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    sim = SimProcess()
    term = Terminal("shell", "--port", sim.port, cols=120, rows=40)
    try:
        assert term.wait_for("]>", timeout=30), term.text()
        term.type("status\r")
        assert term.wait_for("SIP x=", timeout=15), term.text()
        term.type("teleop\r")
        assert term.wait_for("TELEOP [", timeout=15), term.text()
        term.type(UP)
        os.kill(sim.proc.pid, signal.SIGKILL)
        end = time.monotonic() + 30
        while not term.wait_for("aros[disconnected]>", timeout=0.05):  # held: the key repeats
            assert time.monotonic() < end, term.report()
            term.type(UP)
        for _ in range(5):  # and goes on a moment after
            term.type(UP)
        term.type("# typed")
        assert term.wait_for("aros[disconnected]> # typed", timeout=15), term.text()
        term.type(UP)  # a key pressed afterwards is the prompt's again: the history
        assert term.wait_for("aros[disconnected]> teleop", timeout=15), term.text()
        term.type("\x15exit\r")
    finally:
        code = term.close()
        sim.close()
    assert code == 0


def test_a_link_lost_at_the_prompt_is_said_once_with_what_became_of_the_robot(tmp_path):
    """`status` after the loss gave the watchdog sentence as its hint, and the close said it again."""
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    sim = SimProcess()
    term = Terminal("shell", "--port", sim.port, cols=120, rows=40)
    try:
        assert term.wait_for("]>", timeout=30), term.text()
        os.kill(sim.proc.pid, signal.SIGKILL)
        assert term.wait_for("LINK LOST", timeout=15), term.text()  # the dashboard saw it, at the prompt
        term.type("status\r")
        assert term.wait_for("aros[disconnected]>", timeout=15), term.text()
        screen = term.text()
        assert "error: link lost: " in screen, screen
        assert screen.count("watchdog") == 1, screen
        assert "arosctl: link lost: could not send stop; the robot's watchdog stops it within 2 s" in screen
        term.type("exit\r")
    finally:
        code = term.close()
        sim.close()
    assert code == 0


def test_teleop_says_when_the_motors_are_off(tmp_path):
    """↑ with the motors off showed `vel +50 mm/s` as if the robot were driving."""
    term = shell_at_prompt(tmp_path)
    try:
        assert term.wait_for("aros[p3dx-sh@sim]>", timeout=30), term.text()
        term.type("teleop\r")
        assert term.wait_for("TELEOP [", timeout=15), term.text()
        term.type(UP)
        assert term.wait_for("MOTORS OFF (e: on)", timeout=15), term.text()
        term.type("e")
        assert wait_gone(term, "MOTORS OFF", timeout=15), term.text()  # the robot says they are on
        term.type("\x1b")
        assert term.wait_for("left teleop", timeout=15), term.text()
        term.type("exit\r")
    finally:
        code = term.close()
    assert code == 0
