"""The sniff relay: `--keep` relays one client after another with a summary for each and in total,
and the safe close it sends itself for a client that left is marked as its own."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess

from arosctl.protocol.commands import encode
from arosctl.protocol.packet import Packet, PacketParser
from conftest import arosctl_exe


def relay(*args: str) -> tuple[subprocess.Popen[str], str]:
    """`sniff --listen 127.0.0.1:0 --port sim://` and the HOST:PORT it listens on (its first line)."""
    env = {k: v for k, v in os.environ.items() if k != "AROSCTL_CONFIG"}
    proc = subprocess.Popen([*arosctl_exe(), "sniff", "--listen", "127.0.0.1:0", "--port", "sim://", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    assert proc.stdout is not None
    return proc, proc.stdout.readline().strip().removeprefix("tcp://")


def client(address: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*arosctl_exe(), *args, "--port", address], capture_output=True, text=True, timeout=60)


def leave_without_close(address: str) -> None:
    """A client that opens a session, turns the motors on and hangs up: the relay must close it."""
    host, port = address.rsplit(":", 1)
    parser = PacketParser()

    def answer() -> None:
        """Wait for the robot's next whole packet (an echo, its name, a SIP)."""
        while not [item for item in parser.feed(sock.recv(4096)) if isinstance(item, Packet)]:
            pass

    with socket.create_connection((host, int(port)), timeout=10) as sock:
        for wire in (encode("SYNC0"), encode("SYNC1"), encode("SYNC2"), encode("OPEN")):
            sock.sendall(wire)
            answer()  # each step of the handshake answered before the next; OPEN's answer is a SIP
        sock.sendall(encode("ENABLE", 1))


def stop(proc: subprocess.Popen[str]) -> tuple[str, str]:
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    return out, err


def test_keep_relays_one_client_after_another_with_a_summary_each_and_in_total():
    proc, address = relay("--keep", "--json")
    try:
        first = client(address, "status", "--json")
        second = client(address, "sync", "--json")
        leave_without_close(address)
        fourth = client(address, "status", "--json")  # served after the relay closed the third one's session
    finally:
        out, err = stop(proc)
    assert proc.returncode == 0, err
    assert [r.returncode for r in (first, second, fourth)] == [0, 0, 0], (first.stderr, second.stderr, fourth.stderr)
    summaries = [line for line in err.splitlines() if line.startswith("arosctl: sniff: client ")]
    assert [line.split(" (")[0] for line in summaries] == [f"arosctl: sniff: client {n}" for n in (1, 2, 3, 4)], err
    assert all("(127.0.0.1:" in line and address not in line for line in summaries)  # the client, not the listener
    total = [line for line in err.splitlines() if line.startswith("arosctl: sniff: total: ")]
    assert len(total) == 1 and " OPEN 4 " in total[0] and "SYNC0 4" in total[0], err
    records = [json.loads(line) for line in out.splitlines()]
    own = [r for r in records if r.get("by") == "arosctl"]
    # The third client's session, closed by the relay: the stop, the motors it turned on off, CLOSE.
    assert [r["name"] for r in own] == ["VEL", "RVEL", "ENABLE", "CLOSE"], own
    assert all(r["dir"] == "tx" for r in own)
    assert not [r for r in records if r.get("by") not in (None, "arosctl")]
    closes = [r for r in records if r.get("name") == "CLOSE"]
    assert [r.get("by") for r in closes] == [None, None, "arosctl", None]  # the others closed their own


def test_the_relays_own_close_is_marked_in_the_text_lines():
    proc, address = relay()
    try:
        leave_without_close(address)
        out, err = proc.communicate(timeout=30)  # one client, then the relay ends by itself
    finally:
        if proc.poll() is None:
            stop(proc)
    assert proc.returncode == 0, err
    marked = [line for line in out.splitlines() if line.endswith("(sent by arosctl, not the client)")]
    assert [line.split()[2] for line in marked] == ["VEL", "RVEL", "ENABLE", "CLOSE"], out
    assert " ENABLE (4) 1" in out and "ENABLE (4) 1  (sent by" not in out  # the client's own is not marked


def test_a_second_client_is_told_the_relays_client_holds_the_robot_then_is_served_next():
    proc, address = relay("--keep")
    try:
        host, port = address.rsplit(":", 1)
        with socket.create_connection((host, int(port)), timeout=10) as held:
            held.sendall(encode("SYNC0"))
            held.recv(4096)  # relayed: this client holds the robot now
            me = "{}:{}".format(*held.getsockname()[:2])
            refused = client(address, "status")
        served = client(address, "status", "--json")  # once the first has gone, the next is served
    finally:
        _out, err = stop(proc)
    assert refused.returncode == 3, refused.stderr
    assert f"another client holds {me}" in refused.stderr  # the relay's client, not its port to the robot
    assert served.returncode == 0, served.stderr
    assert "arosctl: sniff: client 2 (" in err
