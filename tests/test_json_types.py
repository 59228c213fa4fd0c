"""Every JSON object a command prints says what it is, in `type`: a script reading a batch's mixed
output (a drive, then a status) can tell a motion from a SIP without guessing from the keys."""

from __future__ import annotations

import json
import subprocess

from conftest import arosctl_exe

BATCH = """sync --json
status --json
config --json
drive --enable --distance 50 --json
sonar-poll --once --json
say C5:100 --json
send PULSE --json
"""
# What `say` and `send` put on the wire is no data of a batch's (stderr, with -v): see below.
EXPECTED = ["robot", "sip", "config", "motion", "sonar"]


def objects(*args: str, stdin: str | None = None) -> list[dict]:
    r = subprocess.run([*arosctl_exe(), *args], input=stdin, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return [json.loads(line) for line in r.stdout.splitlines()]


def test_every_robot_commands_json_says_its_type():
    got = objects("run", "--port", "sim://", "-", stdin=BATCH)
    assert [o.get("type") for o in got] == EXPECTED, got


def test_a_one_shot_say_and_send_say_their_type():
    assert [o.get("type") for o in objects("say", "--port", "sim://", "C5:100", "--json")] == ["tune"]
    assert [o.get("type") for o in objects("send", "--port", "sim://", "PULSE", "--json")] == ["command"]


def test_the_offline_commands_json_says_its_type_too():
    assert {o.get("type") for o in objects("send", "--list", "--json")} == {"command_info"}
    assert [o.get("type") for o in objects("decode", "--json", "FA FB 03 00 00 00")] == ["sync0"]
    assert {o.get("type") for o in objects("ports", "--json")} <= {"port"}  # (none on a machine without ports)
