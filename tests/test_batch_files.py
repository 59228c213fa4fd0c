"""Batch files and piped shells: errors name their line, a script is checked whole before its first
line runs, --keep-going's exit code, and a piped shell that prints no prompt."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

from conftest import arosctl_exe
from peers import ScriptedRobot


def run(*args: str, stdin: str | None = None, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "AROSCTL_CONFIG"}
    return subprocess.run([*arosctl_exe(), *args], input=stdin, capture_output=True, text=True, timeout=60, cwd=cwd,
                          env=env)


def errors(r: subprocess.CompletedProcess[str]) -> list[str]:
    return [line for line in r.stderr.splitlines() if line.startswith("arosctl: error:")]


BAD_SCRIPT = """# a script with mistakes after a good first line
drive --enable --vel 100 --for 1
nosuchcommand
status --bogus
send VEL 99999
drive --vel abc
wait soon
drive --distance 100 --turn 90
decode FA FB 03 00 zz
sim --robots 2
"""


def test_a_bad_script_fails_whole_before_anything_is_sent_and_each_error_names_its_line(tmp_path):
    (tmp_path / "script.txt").write_text(BAD_SCRIPT)
    with ScriptedRobot() as peer:
        r = run("run", "--port", peer.port, "script.txt", cwd=tmp_path)
        assert r.returncode == 2, r.stderr
        assert peer.received == []  # not even a SYNC0: the first, good line did not run
    assert errors(r) == [
        "arosctl: error: script.txt:3: no such command 'nosuchcommand'",
        "arosctl: error: script.txt:4: No such option: --bogus",
        "arosctl: error: script.txt:5: VEL 99999 is out of range: valid is -32767…32767 mm/s",
        "arosctl: error: script.txt:6: Invalid value for '--vel': 'abc' is not a valid float.",
        "arosctl: error: script.txt:7: usage: wait SECONDS (a number, 0 or more)",
        "arosctl: error: script.txt:8: choose one motion: --distance, --turn",
        "arosctl: error: script.txt:9: bad hex input: not a hex digit: 'z'",
        "arosctl: error: script.txt:10: 'sim' cannot run inside a batch or the shell",
    ]
    assert r.stdout == "" and "Traceback" not in r.stderr


def test_check_only_checks(tmp_path):
    (tmp_path / "good.txt").write_text("sync --json\ndrive --enable --distance 100\nwait 0.5\nsay C5:100\n"
                                       "send --dry-run VEL 10\ndecode FAFB03000000\ndecode -\nexit 0\n")
    (tmp_path / "bad.txt").write_text(BAD_SCRIPT)
    with ScriptedRobot() as peer:
        good = run("run", "--check", "--port", peer.port, "good.txt", cwd=tmp_path)
        bad = run("run", "--check", "--port", peer.port, "bad.txt", cwd=tmp_path)
        assert peer.received == []
    assert good.returncode == 0 and good.stdout == "" and good.stderr == "", good.stderr
    assert bad.returncode == 2 and len(errors(bad)) == 8


def test_the_checked_script_then_runs(tmp_path):
    (tmp_path / "s.txt").write_text("send --dry-run VEL 10\nstatus --json\n")
    with ScriptedRobot() as peer:
        r = run("run", "--port", peer.port, "s.txt", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        assert peer.received  # it did connect this time
    lines = r.stdout.splitlines()
    assert lines[0].startswith("FA FB") and json.loads(lines[1])["type"] == "sip"
    assert "arosctl> " not in r.stderr  # lines are echoed only with -v


MODEL_SCRIPT = "drive --enable --distance 200\nsonar-poll --sequence 0,99 --count 1\n"
NO_TRANSDUCER = "arosctl: error: seq.txt:2: --sequence: no transducer 99 on this robot (0…15)"
ENABLE, MOVE, POLLING, SONAR = 4, 8, 3, 28


def test_a_line_that_needs_the_robots_model_fails_the_run_before_the_first_line_moves_the_robot(tmp_path):
    # No --model: which transducers exist is known once the robot has said what it is.
    (tmp_path / "seq.txt").write_text(MODEL_SCRIPT)
    with ScriptedRobot() as peer:
        r = run("run", "--port", peer.port, "seq.txt", cwd=tmp_path)
        assert r.returncode == 2, r.stderr
        names = peer.names()
    assert errors(r) == [NO_TRANSDUCER] and r.stdout == ""
    assert {0, 1, 2} <= set(names)  # the handshake: the second check needs the robot's model
    assert not {ENABLE, MOVE, POLLING, SONAR} & set(names), names  # and nothing of the script was sent


def test_with_a_model_a_line_that_needs_it_is_checked_before_any_port_opens(tmp_path):
    (tmp_path / "seq.txt").write_text(MODEL_SCRIPT)
    with ScriptedRobot() as peer:
        checked = run("run", "--check", "--model", "p3dx-sh", "seq.txt", cwd=tmp_path)
        ran = run("run", "--model", "p3dx-sh", "--port", peer.port, "seq.txt", cwd=tmp_path)
        one_shot = run("sonar-poll", "--model", "p3dx-sh", "--port", peer.port, "--sequence", "0,99", cwd=tmp_path)
        assert peer.received == []
    assert checked.returncode == 2 and errors(checked) == [NO_TRANSDUCER]
    assert ran.returncode == 2 and errors(ran) == [NO_TRANSDUCER]
    assert one_shot.returncode == 2 and errors(one_shot) == [
        "arosctl: error: --sequence: no transducer 99 on this robot (0…15)"]


def test_plot_and_sniff_lines_are_checked_with_their_own_arguments(tmp_path):
    (tmp_path / "s.txt").write_text("drive --enable --distance 200\nplot long.aroslog -o x.bogus\n"
                                    "sniff --listen 127.0.0.1:abc --port sim://\nsniff --listen 127.0.0.1:0\n")
    with ScriptedRobot() as peer:
        checked = run("run", "--check", "s.txt", cwd=tmp_path)
        ran = run("run", "--port", peer.port, "s.txt", cwd=tmp_path)
        assert peer.received == []
    for r in (checked, ran):
        assert r.returncode == 2, r.stderr
        assert errors(r) == ["arosctl: error: s.txt:2: cannot tell the image format of 'x.bogus'",
                             "arosctl: error: s.txt:3: bad listen address '127.0.0.1:abc'",
                             "arosctl: error: s.txt:4: --listen needs --port: where the robot is"], r.stderr


def test_checking_plot_and_sniff_lines_opens_nothing(tmp_path):
    # A listener that would wait for a client, a capture to write, files that are not there yet:
    # the check stops before each is opened, so it neither waits nor writes nor fails.
    (tmp_path / "s.txt").write_text("sniff --listen 127.0.0.1:0 --port 127.0.0.1:1 --capture cap.aroslog\n"
                                    "sniff --input later.aroslog --json\nplot later.aroslog -o later.svg\n")
    r = run("run", "--check", "s.txt", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout == "" and r.stderr == "", r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.txt"]


def test_an_error_while_running_names_its_line():
    r = run("run", "--port", "sim://", "-", stdin="status --json\n\ndrive --vel 100 --for 0.1\n")
    assert r.returncode == 6, r.stderr
    assert errors(r) == ["arosctl: error: <stdin>:3: the motors are disabled"]


def test_keep_going_exits_with_the_first_failures_code():
    # line 1 is refused (6: motors off, no --enable), line 3 runs out of time (8): the run says 6
    script = "drive --vel 100 --for 0.1\nstatus --json\ndrive --enable --distance 20000 --timeout 1 --json\nstatus --json\n"
    r = run("run", "--port", "sim://", "--keep-going", "-", stdin=script)
    assert r.returncode == 6, r.stderr
    assert [json.loads(x).get("type") for x in r.stdout.splitlines()].count("sip") == 2
    assert [json.loads(x)["stopped_by"] for x in r.stdout.splitlines() if "stopped_by" in x] == ["timeout"]
    assert "<stdin>:3:" in r.stderr
    stopped = run("run", "--port", "sim://", "-", stdin=script)
    assert stopped.returncode == 6 and stopped.stdout == ""  # without it: the first failure ends the run


def test_run_help_documents_keep_going_and_check():
    text = run("run", "--help").stdout
    assert "first failure" in text and "--check" in text and "exit 2" in text


def test_a_piped_shell_has_no_prompt_stops_at_the_first_error_and_hints_at_help():
    r = run("shell", "--port", "sim://", stdin="get battery_v\nnosuch\nstatus --json\n")
    assert r.returncode == 2
    assert r.stdout == "battery_v = 13.0\n"  # no prompt, no escape codes, and line 3 did not run
    assert errors(r) == ["arosctl: error: <stdin>:2: no such command 'nosuch'"]
    assert "hint: type 'help'" in r.stderr and "arosctl --help" not in r.stderr
    assert "arosctl> " not in r.stderr and "\x1b" not in r.stdout + r.stderr
    bad_option = run("shell", "--port", "sim://", stdin="status --bogus\n")
    assert bad_option.returncode == 2 and "hint: type 'help'" in bad_option.stderr


def test_a_piped_shell_can_keep_going_and_echo_with_v():
    r = run("shell", "--port", "sim://", "--keep-going", "-v", stdin="nosuch\nget battery_v\n")
    assert r.returncode == 2
    assert r.stdout == "battery_v = 13.0\n"
    assert r.stderr.count("arosctl> ") == 2
