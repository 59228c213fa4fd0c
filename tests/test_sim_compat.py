"""`--compat amrisim`: the vendor simulator's CONFIG (byte for byte as the public captures have it)
and its sonar (one ray per transducer, every transducer in every SIP)."""

from __future__ import annotations

import json
import math
import subprocess

import pytest

from arosctl.protocol.commands import encode
from arosctl.protocol.config_packet import decode_config
from arosctl.protocol.decode import decode_packet
from arosctl.protocol.models import get_model
from arosctl.protocol.packet import Packet, PacketParser, packets_in
from arosctl.protocol.sip import Sip
from arosctl.sim.firmware import SimFirmware, SimOptions
from arosctl.sim.world import Segment, World
from conftest import CAPTURES, arosctl_exe

AMRISIM_CAPTURES = {"a_simpleConnect_p3dx.aroslog": "p3dx", "d2_simpleConnect_amigo.aroslog": "amigo",
                    "d4_simpleConnect_peoplebot.aroslog": "peoplebot-sh"}


def config_from_capture(name: str) -> Packet:
    """The CONFIG packet the vendor's simulator sent in a capture (lines `(t) rx HEX`, joined)."""
    stream = bytearray()
    for line in (CAPTURES / name).read_text().splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[1] == "rx":
            stream += bytes.fromhex(parts[2])
    (config,) = [p for p in PacketParser().feed(bytes(stream)) if isinstance(p, Packet) and p.type == 0x20]
    return config


def opened(model: str, world: World, **options) -> SimFirmware:
    fw = SimFirmware(get_model(model), world, seed=1, options=SimOptions(**options))
    for cmd in ("SYNC0", "SYNC1", "SYNC2"):
        fw.receive_data(encode(cmd), 0.0)
    fw.receive_data(encode("OPEN", 1), 0.0)
    fw.data_to_send()
    return fw


@pytest.mark.parametrize("capture", sorted(AMRISIM_CAPTURES))
def test_compat_config_is_the_vendor_simulators_byte_for_byte(capture):
    model = AMRISIM_CAPTURES[capture]
    theirs = config_from_capture(capture)
    fw = opened(model, World(), name="AMRISim", compat="amrisim")  # the name is the only thing to ask for
    fw.receive_data(encode("CONFIG", 1), 0.1)
    (ours,) = [p for p in packets_in(fw.data_to_send()) if p.type == 0x20]
    assert decode_config(ours.payload) == decode_config(theirs.payload)
    assert ours.wire == theirs.wire


def test_compat_config_values_over_sim_url_keep_our_name():
    r = subprocess.run([*arosctl_exe(), "config", "--json", "--port", "sim://p3dx-sh?compat=amrisim"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r.stderr
    c = json.loads(r.stdout)
    for key in ("rotveltop", "transveltop", "rotacctop", "transacctop", "latveltop", "lataccettop"):
        assert c[key] == 9999, key
    assert (c["transvelmax"], c["rotvelmax"], c["transaccel"], c["rotaccel"], c["pwmmax"]) == (3000, 150, 300, 100, 400)
    assert (c["firmware_version"], c["autobaud"], c["serial"], c["name"]) == ("S.0", 2, "SIM", "arosctl-sim")
    for key in ("ticksmm", "lowbattery", "sonarcycle", "shutdownvolts", "frontbumps", "rearbumps"):
        assert c[key] == 0, key
    default = json.loads(subprocess.run([*arosctl_exe(), "config", "--json", "--port", "sim://p3dx-sh"],
                                        capture_output=True, text=True, timeout=30).stdout)
    assert default["transvelmax"] != 3000 and default["ticksmm"] != 0  # the firmware's values stay the default


def single_ray(world: World, x: float, y: float, heading: float) -> float:
    c, s = math.cos(heading), math.sin(heading)
    best = math.inf
    for g in world.segments:
        ex, ey = g.x2 - g.x1, g.y2 - g.y1
        den = c * ey - s * ex
        if abs(den) > 1e-12:
            t = ((g.x1 - x) * ey - (g.y1 - y) * ex) / den
            u = ((g.x1 - x) * s - (g.y1 - y) * c) / den
            if t >= 0 and 0 <= u <= 1:
                best = min(best, t)
    return best


def test_compat_sonar_is_one_ray_per_transducer_every_sip():
    # A post 1.5 m ahead and 0.45 m to the right (about 17° right): inside the 30° cone of the
    # transducer that points 10° right, but off its axis. Walls 4 m around close the room.
    post = [Segment(1500, -450, 1500, -420)]
    room = [Segment(-4000, -4000, 4000, -4000), Segment(4000, -4000, 4000, 4000), Segment(4000, 4000, -4000, 4000),
            Segment(-4000, 4000, -4000, -4000)]
    results = {}
    for compat in (None, "amrisim"):
        world = World(post + room, [], None, "post")
        fw = opened("p3dx-sh", world, compat=compat, sonar_noise_mm=0.0)
        fw.advance(1.0)
        got = [d for d in (decode_packet(p, fw.model) for p in packets_in(fw.data_to_send())) if isinstance(d, Sip)]
        results[compat] = (world, fw, got)
    world, fw, got = results["amrisim"]
    model = fw.model
    for sip in got[1:]:
        assert sorted(i for i, _r in sip.sonar) == list(range(model.sonar_num))  # all 16, every SIP
    for index, rng in got[-1].sonar:
        pose = model.sonar_poses[index]
        heading = math.radians(pose.heading_deg)
        want = min(5000.0, max(100.0, single_ray(world, pose.x_mm, pose.y_mm, heading)))
        assert abs(rng - want) <= model.range_conv, (index, rng, want)
    # The firmware's cone sees the post from the transducer pointing 10° right; the single ray does not.
    straight = min(range(8), key=lambda i: abs(model.sonar_poses[i].heading_deg + 10))
    firmware_sips = results[None][2]
    cone = [r for s in firmware_sips for i, r in s.sonar if i == straight]
    ray = [r for s in got for i, r in s.sonar if i == straight]
    assert cone and ray and max(cone) < 1600 < min(ray)
    assert max(len(s.sonar) for s in firmware_sips) < model.sonar_num  # a few new readings per SIP


def test_compat_sips_are_type_0x32_even_while_moving():
    fw = opened("p3dx-sh", World(), compat="amrisim")
    fw.receive_data(encode("ENABLE", 1) + encode("VEL", 200), 0.0)
    fw.advance(1.0)
    types = [p.type for p in packets_in(fw.data_to_send()) if p.type in (0x32, 0x33)]
    assert types and set(types) == {0x32} and fw.drive.moving


def test_unknown_compat_mode_is_a_usage_error():
    r = subprocess.run([*arosctl_exe(), "sim", "--compat", "mobilesim"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "unknown compatibility mode 'mobilesim'" in r.stderr
