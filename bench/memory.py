"""Peak memory: `arosctl shell` connected for a minute (on a pty, dashboard live), and `sniff --input`
on a one-hour capture (it must stream: its peak should not grow with the file)."""

from __future__ import annotations

import os
import pty
import select
import subprocess
import tempfile
import time
from pathlib import Path

from arosctl.protocol.commands import encode
from bench.common import Row, arosctl_cmd


def _shell_peak_kb(seconds: float) -> int:
    pid, fd = pty.fork()
    if pid == 0:
        os.environ["AROSCTL_HISTORY"] = os.devnull
        cmd = arosctl_cmd("shell", "--port", "sim://")
        os.execv(cmd[0], cmd)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        ready, _, _ = select.select([fd], [], [], 0.1)
        if ready:
            try:
                os.read(fd, 65536)
            except OSError:
                break
    os.write(fd, b"exit\r")
    deadline = time.monotonic() + 10
    while True:
        ready, _, _ = select.select([fd], [], [], 0.1)
        if ready:
            try:
                os.read(fd, 65536)
            except OSError:
                pass
        done, _status, usage = os.wait4(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() > deadline:
            os.kill(pid, 9)
    os.close(fd)
    return usage.ru_maxrss


def write_capture(path: Path, seconds: int) -> None:
    from arosctl.io.aroslog import HEADER, format_line
    from arosctl.protocol.models import get_model
    from arosctl.protocol.packet import Packet, PacketParser
    from arosctl.sim.firmware import SimFirmware
    from arosctl.sim.world import builtin_world

    fw = SimFirmware(get_model("p3dx-sh"), builtin_world(), seed=1)
    for c in (encode("SYNC0"), encode("SYNC1"), encode("SYNC2"), encode("OPEN")):
        fw.receive_data(c, 0.0)
    fw.data_to_send()
    sips = []
    for k in range(1, 101):
        fw.receive_data(encode("PULSE"), k * 0.1)
        sips += [p.wire for p in PacketParser().feed(fw.data_to_send()) if isinstance(p, Packet)]
    with path.open("w") as f:
        f.write(HEADER + "\n")
        t = 1.8e9
        for i in range(seconds * 10):
            f.write(format_line(t + i * 0.1, "rx", sips[i % len(sips)]) + "\n")
            if i % 5 == 0:
                f.write(format_line(t + i * 0.1 + 0.01, "tx", encode("PULSE")) + "\n")


def _sniff_peak_kb(path: Path) -> int:
    proc = subprocess.Popen(arosctl_cmd("sniff", "--input", str(path), "--json", "-q"), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    _, _, usage = os.wait4(proc.pid, 0)
    return usage.ru_maxrss


def run(quick: bool = False) -> list[Row]:
    rows = []
    seconds = 10.0 if quick else 60.0
    rows.append(Row(f"peak RSS: arosctl shell connected {seconds:.0f} s", _shell_peak_kb(seconds) / 1024, "MiB"))
    with tempfile.TemporaryDirectory() as tmp:
        hour, minute = Path(tmp) / "hour.aroslog", Path(tmp) / "minute.aroslog"
        write_capture(hour, 3600)
        write_capture(minute, 60)
        big, small = _sniff_peak_kb(hour), _sniff_peak_kb(minute)
        size = hour.stat().st_size / 1e6
        rows.append(Row(f"peak RSS: sniff --input 1-hour capture ({size:.0f} MB)", big / 1024, "MiB",
                        "streams (flat in file size)", f"1-minute capture: {small / 1024:.1f} MiB",
                        big < small * 1.5))
    return rows
