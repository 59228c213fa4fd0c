"""Bad input is a usage error wherever it is typed: on the command line, in a script, in the shell.

Each check drives the real command line. A usage error is exit 2 with one line that names the bad
word, refused before any port is opened (the robot peer sees no byte), and `run --check` refuses
it too. Errors writing the output are one line and exit 7 in both lanes, never a traceback.
"""

from __future__ import annotations

import os
import subprocess

import pytest

from conftest import arosctl_exe
from peers import ScriptedRobot


def arosctl(*args: str, stdin: str | None = None, fast: bool = True, **kw) -> subprocess.CompletedProcess:
    env = {**os.environ, "COLUMNS": "100"}
    env.pop("AROSCTL_NO_FAST", None)
    if not fast:
        env["AROSCTL_NO_FAST"] = "1"
    return subprocess.run([*arosctl_exe(), *args], input=stdin, capture_output=True, text=True, env=env,
                          timeout=60, **kw)


def assert_usage(r: subprocess.CompletedProcess, *words: str) -> None:
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "internal error" not in r.stderr and "Traceback" not in r.stderr, r.stderr
    for w in words:
        assert w in r.stderr, (w, r.stderr)


# ---- a tone's duration must be a finite number ---------------------------------------------------

BAD_TONES = ["C5:nan", "C5:inf", "C5:-inf", "rest:nan", "200:inf", "inf:60", "1e400:60"]


@pytest.mark.parametrize("tone", BAD_TONES)
def test_a_non_finite_tone_is_a_usage_error_in_a_dry_run(tone):
    assert_usage(arosctl("say", "--dry-run", tone), "arosctl: error: ")


@pytest.mark.parametrize("tone", ["C5:nan", "C5:inf", "C5:-inf"])
def test_a_non_finite_tone_is_refused_before_the_port_opens(tone):
    with ScriptedRobot() as peer:
        r = arosctl("say", "--port", peer.port, tone)
        assert_usage(r, f"bad tone '{tone}'")
        assert not peer.received  # nothing was sent: not even SYNC0


def test_a_non_finite_tone_in_a_script_names_its_line(tmp_path):
    script = tmp_path / "tune.txt"
    script.write_text("say C4:100\nsay C5:nan\n")
    with ScriptedRobot() as peer:
        r = arosctl("run", "--port", peer.port, str(script))
        assert_usage(r, f"{script}:2: bad tone 'C5:nan'")
        assert not peer.received  # the check refused the script before connecting
    assert_usage(arosctl("run", "--check", str(script)), f"{script}:2: bad tone 'C5:nan'")


def test_a_non_finite_tone_in_the_shell_is_a_usage_error():
    r = arosctl("shell", "--port", "sim://", stdin="say C5:inf\n")
    assert_usage(r, "<stdin>:1: bad tone 'C5:inf'")


# ---- exit codes of scripts and the shell are 0…255 -----------------------------------------------


@pytest.mark.parametrize("code", ["256", "300", "-1", "abc", "1 2"])
def test_an_exit_code_that_no_process_can_have_is_a_usage_error(code, tmp_path):
    r = arosctl("run", "--port", "sim://", "-", stdin=f"exit {code}\n")
    assert_usage(r, "<stdin>:1: ", "exit")
    script = tmp_path / "s.txt"
    script.write_text(f"status\nexit {code}\n")
    assert_usage(arosctl("run", "--check", str(script)), f"{script}:2: ")


def test_an_exit_code_in_range_is_the_exit_status():
    assert arosctl("run", "--port", "sim://", "-", stdin="exit 255\n").returncode == 255
    assert arosctl("run", "--port", "sim://", "-", stdin="exit 3\nstatus\n").returncode == 3
    assert arosctl("run", "--port", "sim://", "-", stdin="exit\n").returncode == 0


@pytest.mark.parametrize("code", ["256", "300"])
def test_the_shell_refuses_an_exit_code_out_of_range(code):
    r = arosctl("shell", "--port", "sim://", stdin=f"exit {code}\n")
    assert_usage(r, f"<stdin>:1: exit {code}: the exit code must be a number 0…255")
    assert arosctl("shell", "--port", "sim://", stdin="exit 7\n").returncode == 7
