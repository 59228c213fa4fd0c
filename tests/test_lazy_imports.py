"""One-shot commands load only what they use: the real CLI in a subprocess, then a look at sys.modules.

A live command over TCP needs no capture writer, simulator, serial, shell, sniffing or the decoders
of packets that never arrived; `decode` of a non-SIP packet loads no more than a SIP's does."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from arosctl.sim.clock import SimClock
from arosctl.sim.factory import SimSpec, make_robot
from arosctl.sim.server import SimServer

SIP = ("FA FB 2F 32 E8 03 D0 07 00 04 C8 00 FA 00 82 00 00 00 04 1F 00 00 03 00 DC 05 04 C4 09 07 88 13 00 00 00 FF "
       "FF 81 00 00 96 00 00 00 00 00 81 00 C9 8A")

# Run the console entry point as `arosctl ARGS`, then report the loaded modules on stderr's last line.
_PROBE = """
import json, sys
sys.argv = ["arosctl", *sys.argv[1:]]
from arosctl.cli.entry import run
try:
    run()
except SystemExit as exc:
    code = exc.code
sys.stdout.flush()
print("MODULES " + json.dumps({"rc": code, "modules": sorted(sys.modules)}), file=sys.stderr)
"""

NEVER_LIVE = ("arosctl.io", "arosctl.sim", "arosctl.sniffing", "arosctl.protocol.server_packets",
              "arosctl.protocol.laser_scan", "serial",
              "prompt_toolkit", "rich", "tomllib", "gzip", "arosctl.ui",
              "dataclasses")  # defining one costs a one-shot command half a millisecond; the live path has none


@pytest.fixture(scope="module")
def loaded(tmp_path_factory):
    """Run arosctl in a child and report its exit code and the modules it imported."""
    home = str(tmp_path_factory.mktemp("home"))  # no config file there: no profile to read

    def run(*args: str) -> tuple[int, set[str]]:
        return _loaded(home, *args)

    return run


def _loaded(home: str, *args: str) -> tuple[int, set[str]]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("AROSCTL_")}
    env.update(HOME=home, XDG_CONFIG_HOME=home)
    r = subprocess.run([sys.executable, "-c", _PROBE, *args], capture_output=True, text=True, timeout=60, env=env)
    last = [line for line in r.stderr.splitlines() if line.startswith("MODULES ")]
    assert last, r.stderr
    report = json.loads(last[-1][len("MODULES "):])
    return report["rc"], set(report["modules"])


@pytest.fixture(scope="module")
def tcp_sim():
    server = SimServer(SimClock())
    ep = server.add_tcp(make_robot(SimSpec("p3dx-sh", seed=3), now=0.0), "127.0.0.1", 0)
    with server:
        yield f"tcp://{ep.label}"


def _unwanted(modules: set[str]) -> list[str]:
    return sorted(m for m in modules if any(m == n or m.startswith(n + ".") for n in NEVER_LIVE))


@pytest.mark.parametrize("args", [["status", "--json"], ["sync", "--json"], ["send", "VEL", "0"]],
                         ids=["status", "sync", "send"])
def test_one_shot_commands_over_tcp_load_only_what_they_use(loaded, tcp_sim, args):
    rc, modules = loaded(args[0], "--port", tcp_sim, *args[1:])
    assert rc == 0
    assert "arosctl.runtime.robot" in modules  # it did talk to the robot
    assert _unwanted(modules) == []


def test_capture_is_loaded_only_with_capture(loaded, tcp_sim, tmp_path):
    rc, modules = loaded("status", "--port", tcp_sim, "--capture", str(tmp_path / "c.aroslog"))
    assert rc == 0 and "arosctl.io.aroslog" in modules
    assert (tmp_path / "c.aroslog").read_text().count(" rx ") > 0


def test_decoding_a_non_sip_packet_loads_no_more_than_a_sip(loaded):
    rc_sip, sip = loaded("decode", SIP)
    rc_echo, echo = loaded("decode", "FA FB 03 00 00 00")
    assert rc_sip == rc_echo == 0
    ours = lambda mods: {m for m in mods if m.startswith("arosctl")}  # noqa: E731
    assert ours(echo) - ours(sip) <= {"arosctl.protocol.session_packets"}
    for modules in (sip, echo):
        assert not {"arosctl.protocol.server_packets", "arosctl.protocol.config_packet", "typer"} & modules


def test_a_packets_decoder_module_loads_when_that_packet_arrives(loaded):
    rc, modules = loaded("decode", "FA FB 0B 90 40 E2 01 00 0F 04 F6 FF 77 B9")  # ENCODER
    assert rc == 0 and "arosctl.protocol.server_packets" in modules
    assert "arosctl.protocol.config_packet" not in modules


_GC_PROBE = """
import gc, json, sys
import arosctl.cli.main as m
seen = {}
real = m.main
def main(argv):
    seen.update(enabled=gc.isenabled(), frozen=gc.get_freeze_count())
    return real(argv)
m.main = main
sys.argv = ["arosctl", *sys.argv[1:]]
from arosctl.cli.entry import run
try:
    run()
except SystemExit as exc:
    seen.update(rc=exc.code, frozen_at_exit=gc.get_freeze_count())
print("GC " + json.dumps(seen), file=sys.stderr)
"""


def test_start_up_is_frozen_for_the_collector_and_the_command_runs_with_it_on(tcp_sim):
    """Start-up's objects live until the exit: frozen, never scanned; a long-running command
    (`sim`, `shell`) still has its garbage collected; and at the exit nothing is scanned."""
    r = subprocess.run([sys.executable, "-c", _GC_PROBE, "sync", "--port", tcp_sim], capture_output=True, text=True,
                       timeout=60)
    seen = json.loads(next(line for line in r.stderr.splitlines() if line.startswith("GC "))[3:])
    assert seen["rc"] == 0
    assert seen["enabled"] is True
    assert seen["frozen"] > 10_000  # Typer and the app, imported with collection off
    assert seen["frozen_at_exit"] > seen["frozen"]  # what the command loaded and made, too
