"""Traffic on the command line: replay --serve, sniff as a pty relay and as a passive tap."""

from __future__ import annotations

import json
import os
import subprocess

from arosctl.sim.clock import SimClock
from arosctl.sim.factory import SimSpec, make_robot
from arosctl.sim.server import SimServer
from conftest import arosctl_exe
from peers import ScriptedRobot


def run(*args: str, env: dict | None = None, stdin: str | None = None, timeout: float = 60):
    return subprocess.run([*arosctl_exe(), *args], capture_output=True, text=True, timeout=timeout, input=stdin,
                          env={**os.environ, **(env or {})})


def test_replay_serve_plays_the_robot_side_to_a_client(tmp_path):
    cap = tmp_path / "s.aroslog"
    assert run("sync", "--port", "sim://", "--capture", str(cap)).returncode == 0
    proc = subprocess.Popen([*arosctl_exe(), "replay", str(cap), "--serve", "127.0.0.1:0", "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        where = proc.stdout.readline().strip()
        assert where.startswith("tcp://127.0.0.1:")
        r = run("sync", "--port", where, "--json")  # a client connecting to the replay gets the recorded robot
        assert r.returncode == 0, r.stderr
        assert json.loads(r.stdout)["name"] == "arosctl-sim"
        out, _err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    lines = [json.loads(x) for x in out.splitlines() if x.startswith("{")]
    assert any(o["dir"] == "rx" and o["type"] == "sync2" for o in lines)
    assert any(o["dir"] == "tx" and o.get("name") == "SYNC0" for o in lines)


def test_sniff_listen_pty_relays_a_serial_client():
    server = SimServer(SimClock())
    ep = server.add_tcp(make_robot(SimSpec(), now=0.0), "127.0.0.1", 0)
    with server:
        proc = subprocess.Popen([*arosctl_exe(), "sniff", "--listen", "pty", "--port", f"tcp://{ep.label}", "--json",
                                 "--duration", "6"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            path = proc.stdout.readline().strip()
            assert path.startswith("/dev/pts/")
            r = run("sync", "--port", path, "--json")
            assert r.returncode == 0, r.stderr
            out, _ = proc.communicate(timeout=20)
        finally:
            if proc.poll() is None:
                proc.kill()
    sniffed = [json.loads(x) for x in out.splitlines()]
    assert {"SYNC0", "SYNC1", "SYNC2", "OPEN", "CLOSE"} <= {o.get("name") for o in sniffed if o["dir"] == "tx"}
    assert any(o["type"] == "config" for o in sniffed if o["dir"] == "rx")


def test_sniff_passive_tap_only_listens():
    with ScriptedRobot(transport="pty", start_open=True) as peer:
        r = run("sniff", "--port", peer.port, "--dir", "rx", "--count", "5", "--json", timeout=30)
        assert r.returncode == 0, r.stderr
        out = [json.loads(x) for x in r.stdout.splitlines()]
        assert len(out) == 5 and all(o["dir"] == "rx" and o["type"] == "sip" for o in out)
        assert peer.received == []  # a tap never sends a byte


def test_replay_reads_every_format_sniff_reads(tmp_path):
    spy = tmp_path / "client.log"
    spy.write_text("000000.002 TX   0000  FA FB 03 00 00 00                                ......\n")
    raw = tmp_path / "client.bin"
    raw.write_bytes(bytes.fromhex("FAFB03000000"))  # SYNC0, with no framing or times: the client's side
    for capture in (spy, raw):
        r = run("replay", str(capture), "--to", "sim://", "--json")
        assert r.returncode == 0, r.stderr
        out = [json.loads(x) for x in r.stdout.splitlines()]
        assert ("tx", "SYNC0") in [(o["dir"], o.get("name")) for o in out]
        assert ("rx", "sync0") in [(o["dir"], o.get("type")) for o in out]  # the simulator echoed it


def test_open_records_knows_the_format_by_name_then_by_content(tmp_path):
    from arosctl.io.reader import guess_format

    log = tmp_path / "noname"
    log.write_text("# comment\n(1.0) tx FAFB03000000\n")
    spy = tmp_path / "spy.txt"
    spy.write_text("000000.002 TX   0000  FA FB 03 00 00 00                                ......\n")
    named = tmp_path / "dump.bin"
    named.write_text("(1.0) tx FAFB03000000\n")  # the suffix decides
    assert [guess_format(str(p)) for p in (log, spy, named)] == ["aroslog", "spy", "raw"]
    assert guess_format("x.aroslog.gz") == "aroslog" and guess_format("-") == "aroslog"
