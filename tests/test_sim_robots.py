"""Robots of one simulator are obstacles to each other: they bump, stall, and see each other."""

from __future__ import annotations

import math

from arosctl.protocol.commands import encode
from arosctl.protocol.decode import decode_packet
from arosctl.protocol.models import get_model
from arosctl.protocol.packet import packets_in
from arosctl.protocol.server_packets import SimLaserExtended
from arosctl.protocol.sip import Sip
from arosctl.sim.factory import SimSpec, make_robot
from arosctl.sim.firmware import SimFirmware
from arosctl.sim.world import World


def opened(fw: SimFirmware) -> SimFirmware:
    for cmd in ("SYNC0", "SYNC1", "SYNC2"):
        fw.receive_data(encode(cmd), 0.0)
    fw.receive_data(encode("OPEN", 1), 0.0)
    fw.data_to_send()
    return fw


def sips(fw: SimFirmware) -> list[Sip]:
    return [d for d in (decode_packet(p, fw.model) for p in packets_in(fw.data_to_send())) if isinstance(d, Sip)]


def test_two_robots_driving_at_each_other_both_stall_before_overlapping():
    world = World([], [], None, "empty")  # nothing but the two robots (a model with bumpers)
    a = opened(SimFirmware(get_model("peoplebot-sh"), world, start=(0, 0, 0), seed=1))
    b = opened(SimFirmware(get_model("peoplebot-sh"), world, start=(3000, 0, 180), seed=2))
    for fw in (a, b):
        fw.receive_data(encode("ENABLE", 1) + encode("VEL", 400), 0.0)
    closest = math.inf
    last: dict[int, Sip] = {}
    t = 0.0
    while t < 10.0:
        t = round(t + 0.1, 1)
        for k, fw in enumerate((a, b)):
            fw.receive_data(encode("PULSE"), t)  # keep-alive; the firmware steps physics up to t
            got = sips(fw)
            if got:
                last[k] = got[-1]
        closest = min(closest, math.dist(a.pose[:2], b.pose[:2]))
    assert closest >= a.radius + b.radius - 1e-6, "the footprints overlapped"
    assert math.dist(a.pose[:2], b.pose[:2]) < a.radius + b.radius + 20  # they did meet
    for k in (0, 1):
        sip = last[k]
        assert sip.left_stall and sip.right_stall and sip.front_bumper_bits == 0x1F, f"robot {k + 1} did not stall"
    # Backing away is allowed (the bumpers clear as soon as it moves).
    a.receive_data(encode("VEL", -200), t)
    a.advance(t + 1.0)
    assert not sips(a)[-1].left_stall and math.dist(a.pose[:2], b.pose[:2]) > a.radius + b.radius + 100


def test_robots_see_each_other_with_sonar_and_laser():
    world = World([], [], None, "empty")
    a = opened(SimFirmware(get_model("p3dx-sh"), world, start=(0, 0, 0), seed=1))
    b = SimFirmware(get_model("p3dx-sh"), world, start=(2000, 0, 90), seed=2)
    a.receive_data(b"".join(encode(c, v) for c, v in (("SIM_LRF_ENABLE", 2),)), 0.0)
    a.advance(1.0)
    packets = [decode_packet(p, a.model) for p in packets_in(a.data_to_send())]
    front_sonar = [r for s in packets if isinstance(s, Sip) for i, r in s.sonar if i in (3, 4)]
    assert front_sonar and all(abs(r - (2000 - b.radius - 170)) < 60 for r in front_sonar), front_sonar
    laser = [p for p in packets if isinstance(p, SimLaserExtended)]
    ranges = [r.range for p in laser if p.first_index == 64 for r in p.readings]  # readings 64–95: −26°…5°
    ahead = ranges[90 - 64]
    assert ahead == round(2000 - b.radius - 21)  # the other robot's footprint, seen from the laser 21 mm ahead


def test_sim_robots_n_start_one_metre_apart_in_one_world():
    world = World([], [], None, "empty")
    robots = [make_robot(SimSpec(), now=0.0, world=world, index=k) for k in range(3)]
    assert [fw.pose[1] for fw in robots] == [0.0, 1000.0, 2000.0]
    assert len(world.bodies) == 3
