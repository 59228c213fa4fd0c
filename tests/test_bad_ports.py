"""Bad ports give the documented exit code and a one-line message with a hint."""

from __future__ import annotations

import errno
import fcntl
import os
import socket
import subprocess

import pytest

from arosctl.links.resolve import _serial_error, parse_port
from conftest import arosctl_exe
from peers import ScriptedRobot


def run(*args: str, timeout: float = 30) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*arosctl_exe(), *args], capture_output=True, text=True, timeout=timeout)


def assert_one_line_error(r: subprocess.CompletedProcess[str], code: int, *words: str) -> None:
    assert r.returncode == code, (r.returncode, r.stderr)
    assert r.stdout == ""
    errors = [line for line in r.stderr.splitlines() if line.startswith("arosctl: error:")]
    assert len(errors) == 1, r.stderr
    hints = [line for line in r.stderr.splitlines() if line.strip().startswith("hint:")]
    assert hints, r.stderr
    for w in words:
        assert w in r.stderr
    assert "Traceback" not in r.stderr


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_no_such_device():
    assert_one_line_error(run("sync", "--port", "/dev/ttyNOSUCH9"), 3, "no such device", "arosctl ports")


def test_not_a_serial_port():
    assert_one_line_error(run("sync", "--port", "/dev/null"), 3, "not a serial port")


def test_busy_port():
    with ScriptedRobot(transport="pty") as peer:
        fd = os.open(peer.port, os.O_RDWR | os.O_NOCTTY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            assert_one_line_error(run("sync", "--port", peer.port), 3, "busy", "another program")
        finally:
            os.close(fd)


def test_connection_refused():
    assert_one_line_error(run("sync", "--port", f"127.0.0.1:{free_port()}"), 3, "refused", "arosctl sim")


def test_unknown_host():
    assert_one_line_error(run("sync", "--port", "no-such-host.invalid:8101"), 3, "unknown host")


def test_bad_url_scheme():
    assert_one_line_error(run("sync", "--port", "nosuch://x"), 3, "cannot open")


def test_no_sync_from_a_silent_robot():
    with ScriptedRobot(mute=True) as peer:
        assert_one_line_error(run("sync", "--port", peer.port, "--timeout", "1"), 4, "no robot answered",
                              "another client")


def test_bad_baud_is_a_usage_error():
    assert_one_line_error(run("sync", "--port", "sim://", "--baud", "fast"), 2, "bad baud rate")


@pytest.mark.parametrize(("code", "words"), [(errno.EACCES, "dialout"), (errno.EBUSY, "another program"),
                                             (errno.ENOENT, "arosctl ports")])
def test_serial_errors_map_to_hints(code, words):
    exc = OSError(code, os.strerror(code))
    assert words in (_serial_error("/dev/ttyUSB0", exc).hint or "")


@pytest.mark.parametrize(("text", "kind"), [
    ("/dev/ttyUSB0", "serial"), ("COM3", "serial"), ("localhost:8101", "tcp"), ("tcp://10.0.0.5:4001", "tcp"),
    ("[::1]:8101", "tcp"), ("socket://localhost:7777", "url"), ("loop://", "url"), ("sim://p3at-sh", "sim"),
    (None, "auto"),
])
def test_port_strings_are_classified(text, kind):
    assert parse_port(text).kind == kind
