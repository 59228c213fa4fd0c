"""The exit-code contract (README "Exit codes"), row by row over the real command line: the same
mistake gives the same code however it is spelled, files are exit 7 with their name, and a reader
that leaves a pipe early is not an error."""

from __future__ import annotations

import gzip
import json
import os
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from conftest import CAPTURES, arosctl_exe
from peers import ScriptedRobot

CAPTURE = CAPTURES / "a_simpleConnect_p3dx.aroslog"


@dataclass(frozen=True)
class Row:
    args: tuple[str, ...]
    code: int
    words: tuple[str, ...] = ()  # each must be in stderr
    env: dict[str, str] = field(default_factory=dict)
    stdout_closed: bool = False  # the reader has gone before the first write


def row(*args: str, code: int, words: tuple[str, ...] = (), env: dict[str, str] | None = None,
        stdout_closed: bool = False) -> Row:
    return Row(args, code, words, env or {}, stdout_closed)


ROWS = {
    # files: exit 7 with the file's name
    "truncated .gz to sniff": row("sniff", "--input", "t.aroslog.gz", code=7,
                                  words=("cannot read t.aroslog.gz: truncated gzip stream (after",)),
    "truncated .gz to replay": row("replay", "t.aroslog.gz", "--to", "sim://", code=7,
                                   words=("cannot read t.aroslog.gz: truncated gzip stream (after",)),
    "corrupt .gz to sniff": row("sniff", "--input", "c.aroslog.gz", code=7, words=("cannot read c.aroslog.gz",)),
    "replay of an empty file": row("replay", "empty.aroslog", "--to", "sim://", code=7, words=("empty.aroslog",)),
    "replay of a binary file": row("replay", "binary.aroslog", "--to", "sim://", code=7,
                                   words=("binary.aroslog is not an .aroslog capture",)),
    "sniff of a missing file": row("sniff", "--input", "nosuch.aroslog", code=7, words=("nosuch.aroslog",)),
    # config files: exit 7 naming the file, the table and the key
    "config: a word for a number": row("sync", "--profile", "lab", code=7, env={"AROSCTL_CONFIG": "abc.toml"},
                                       words=('abc.toml: [profiles.lab] timeout: expected a number, got "abc"',)),
    "config: a number for a port": row("sync", code=7, env={"AROSCTL_CONFIG": "port42.toml"},
                                       words=("port42.toml: [defaults] port: expected a non-empty string, got 42",)),
    "config: a binary file": row("sync", code=7, env={"AROSCTL_CONFIG": "binary.toml"},
                                 words=("binary.toml: not a text file",)),
    "config: not TOML": row("sync", code=7, env={"AROSCTL_CONFIG": "broken.toml"},
                            words=("broken.toml: not valid TOML",)),
    "config: a named file that is not there": row("sync", "--port", "sim://", code=7,
                                                  env={"AROSCTL_CONFIG": "/nonexistent.toml"},
                                                  words=("/nonexistent.toml does not exist",)),
    # the same mistake through every door
    "map: sim --map": row("sim", "--map", "/nonexist.map", code=7, words=("/nonexist.map",)),
    "map: sim://?map=": row("sync", "--port", "sim://?map=/nonexist.map", code=7, words=("/nonexist.map",)),
    "model: sim --model": row("sim", "--model", "nosuch", code=2, words=("unknown robot model", "p3dx-sh")),
    "model: sim://MODEL": row("sync", "--port", "sim://nosuchmodel", code=2, words=("unknown robot model", "p3dx-sh")),
    "model: --model": row("status", "--port", "sim://", "--model", "nosuch", code=2, words=("p3dx-sh",)),
    "sim:// option": row("sync", "--port", "sim://?colour=red", code=2, words=("unknown sim:// option",)),
    "TCP port: :99999": row("sync", "--port", "127.0.0.1:99999", code=2, words=("99999",)),
    "TCP port: :abc": row("sync", "--port", "127.0.0.1:abc", code=2, words=("127.0.0.1:abc",)),
    "empty --port": row("sync", "--port", "", code=2, words=("--port is empty",)),
    # values checked up front
    "sim --listen ports past 65535": row("sim", "--listen", "127.0.0.1:65535", "--robots", "3", code=2,
                                         words=("65535",)),
    "drive --vel nan": row("drive", "--port", "sim://", "--enable", "--vel", "nan", "--for", "1", code=2,
                           words=("--vel: nan is not a finite number",)),
    "drive --vel inf": row("drive", "--port", "sim://", "--enable", "--vel", "inf", "--for", "1", code=2,
                           words=("--vel: inf is not a finite number",)),
    "sim --start X,Y": row("sim", "--start", "1,2", code=2, words=("bad start pose '1,2'", "X,Y,TH")),
    "decode of bad hex": row("decode", "FA FB zz", code=2, words=("not a hex digit",)),
    "drive --vel above CONFIG: limited, said": row("drive", "--port", "sim://", "--enable", "--vel", "3000", "--for",
                                                   "0.1", code=0, words=("limited to 2200 mm/s",)),
    "sniff --type NOSUCH": row("sniff", "--input", str(CAPTURE), "--type", "NOSUCH", code=2,
                               words=("NOSUCH", "SIP", "CONFIG")),
    # a reader that leaves early: quietly, 141 as coreutils
    "pipe closed: sync": row("sync", "--port", "sim://", code=141, stdout_closed=True),
    "pipe closed: status --watch --json": row("status", "--port", "sim://", "--watch", "--json", code=141,
                                              stdout_closed=True),
    "pipe closed: send --list": row("send", "--list", code=141, stdout_closed=True),
    "pipe closed: fast lane": row("send", "--dry-run", "VEL", "100", code=141, stdout_closed=True),
}


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("contract")
    whole = gzip.compress(CAPTURE.read_bytes())
    (d / "t.aroslog.gz").write_bytes(whole[: len(whole) // 2])
    (d / "c.aroslog.gz").write_bytes(whole[:20] + bytes(200) + whole[220:])
    (d / "empty.aroslog").write_bytes(b"")
    (d / "binary.aroslog").write_bytes(bytes(range(256)) * 4)
    (d / "abc.toml").write_text('[profiles.lab]\ntimeout = "abc"\n')
    (d / "port42.toml").write_text("[defaults]\nport = 42\n")
    (d / "binary.toml").write_bytes(b"\xff\xfe\x00port = \x80\x81\n")
    (d / "broken.toml").write_text("[defaults\nport = sim://\n")
    return d


def run_row(r: Row, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "AROSCTL_NO_FAST": "", **r.env}
    env.pop("AROSCTL_CONFIG", None) if "AROSCTL_CONFIG" not in r.env else None
    if not r.stdout_closed:
        return subprocess.run([*arosctl_exe(), *r.args], cwd=cwd, env=env, capture_output=True, text=True,
                              timeout=60)
    read_end, write_end = os.pipe()
    os.close(read_end)  # nobody will read: the first write meets a closed pipe
    try:
        p = subprocess.run([*arosctl_exe(), *r.args], cwd=cwd, env=env, stdout=write_end, stderr=subprocess.PIPE,
                           text=True, timeout=60)
    finally:
        os.close(write_end)
    return subprocess.CompletedProcess(p.args, p.returncode, "", p.stderr)


@pytest.mark.parametrize("name", ROWS)
def test_exit_code(name: str, files: Path) -> None:
    r = ROWS[name]
    p = run_row(r, files)
    assert p.returncode == r.code, (name, p.returncode, p.stderr)
    assert "Traceback" not in p.stderr
    for w in r.words:
        assert w in p.stderr, (name, p.stderr)
    if r.code not in (0, 141):
        errors = [line for line in p.stderr.splitlines() if line.startswith("arosctl: error:")]
        assert len(errors) == 1, p.stderr
    if r.stdout_closed:
        assert "error" not in p.stderr.lower() and "Exception ignored" not in p.stderr, p.stderr


def test_a_truncated_capture_prints_the_packets_before_the_damage(files: Path) -> None:
    p = run_row(row("sniff", "--input", "t.aroslog.gz", "--json", code=7), files)
    assert p.returncode == 7, p.stderr
    shown = [json.loads(line) for line in p.stdout.splitlines()]
    packets = [o for o in shown if o.get("type") != "junk"]
    n = int(p.stderr.split("(after ")[1].split(" packets)")[0])
    assert n > 10 and len(packets) == n
    whole = subprocess.run([*arosctl_exe(), "sniff", "--input", str(CAPTURE), "--json"], capture_output=True,
                           text=True, timeout=60)
    assert whole.stdout.splitlines()[: len(shown)] == p.stdout.splitlines()


@pytest.mark.parametrize("args", [["sniff", "--input", "nosuch.aroslog"], ["sniff", "--input", "."],
                                  ["sniff", "--input", "nosuch.aroslog", "--json"],
                                  ["replay", "nosuch.aroslog", "--to", "sim://"]])
def test_an_input_that_cannot_be_opened_is_the_only_thing_said(args: list[str], files: Path) -> None:
    """sniff said `0 packets in 0.0 s` of a file it never opened, before saying it could not."""
    p = run_row(row(*args, code=7), files)
    assert p.returncode == 7, p.stderr
    said = [line for line in p.stderr.splitlines() if not line.startswith("  hint:")]
    assert len(said) == 1 and said[0].startswith("arosctl: error: cannot read "), p.stderr
    assert p.stdout == ""


def test_a_missing_default_config_file_is_no_error(tmp_path: Path) -> None:
    env = {**os.environ, "XDG_CONFIG_HOME": str(tmp_path / "none"), "HOME": str(tmp_path)}
    env.pop("AROSCTL_CONFIG", None)
    p = subprocess.run([*arosctl_exe(), "sync", "--port", "sim://", "--json"], env=env, capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 0, p.stderr


def test_a_closed_pipe_still_stops_the_robot_and_closes_the_session() -> None:
    with ScriptedRobot() as peer:
        proc = subprocess.Popen([*arosctl_exe(), "status", "--port", peer.port, "--watch", "--json"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            assert proc.stdout is not None
            first = proc.stdout.readline()
            assert json.loads(first)["type"] == "sip"
            proc.stdout.close()  # as `| head -1` does
            _, err = proc.communicate(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == 141, err
        assert "error" not in err.lower(), err
        assert peer.wait_until(lambda p: bool(p.received) and p.received[-1].type == 2, timeout=10)  # CLOSE
        from arosctl.protocol.commands import encode

        wires = [s.wire for s in peer.received]
        assert encode("VEL", 0) in wires[-4:] and wires[-1] == encode("CLOSE", 1)


def readme_exit_table() -> list[tuple[int, str]]:
    import re

    from conftest import ROOT

    section = (ROOT / "README.md").read_text().split("## Exit codes", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| (\d+) \| (.*) \|$", section, flags=re.M)
    return [(int(code), text.replace("`", "").replace("\\|", "|")) for code, text in rows]


def test_the_readme_exit_table_is_the_whole_truth_and_the_man_page_says_the_same() -> None:
    from arosctl.cli.exitcodes import ExitStatus
    from arosctl.docgen import EXIT_CODES

    table = readme_exit_table()
    assert [code for code, _ in table] == sorted(int(s) for s in ExitStatus)
    assert table == EXIT_CODES
    codes_used = {r.code for r in ROWS.values()}
    assert codes_used <= {int(s) for s in ExitStatus}


def test_ctrl_c_while_reading_a_file_is_an_interruption() -> None:
    import signal

    proc = subprocess.Popen([*arosctl_exe(), "sniff", "--input", "-"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdin is not None and proc.stdout is not None
        proc.stdin.write(CAPTURE.read_text().split("\n", 3)[0] + "\n" + "(1.0) tx FAFB03000000\n")
        proc.stdin.flush()
        assert "SYNC0" in proc.stdout.readline()  # it is reading, and the file goes on (stdin stays open)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
