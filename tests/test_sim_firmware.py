"""The simulated firmware on its own: sans-IO, driven packet by packet with a fake clock."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arosctl.protocol.commands import encode
from arosctl.protocol.decode import decode_packet
from arosctl.protocol.models import MODELS, get_model
from arosctl.protocol.packet import frame, packets_in
from arosctl.protocol.server_packets import Encoder, IoPacket, Reset, SimStat, Sync2
from arosctl.protocol.sip import Sip
from arosctl.sim.firmware import SimFirmware
from arosctl.sim.world import Segment, World, builtin_world


def firmware(model: str = "p3dx-sh", world: World | None = None, **kw) -> SimFirmware:
    return SimFirmware(get_model(model), world or builtin_world(), seed=1, **kw)


def decoded(fw: SimFirmware, model: str = "p3dx-sh"):
    return [decode_packet(p, get_model(model)) for p in packets_in(fw.data_to_send())]


def opened(model: str = "p3dx-sh", world: World | None = None) -> SimFirmware:
    fw = firmware(model, world)
    for cmd in ("SYNC0", "SYNC1", "SYNC2"):
        fw.receive_data(encode(cmd), 0.0)
    fw.receive_data(encode("OPEN", 1), 0.0)
    fw.data_to_send()
    return fw


def sips(fw: SimFirmware, model: str = "p3dx-sh") -> list[Sip]:
    return [d for d in decoded(fw, model) if isinstance(d, Sip)]


@pytest.mark.parametrize("model", sorted(MODELS))
def test_handshake_and_identity_for_every_model(model):
    fw = firmware(model)
    fw.receive_data(encode("SYNC0"), 0.0)
    assert fw.data_to_send() == frame(b"\x00")
    fw.receive_data(encode("SYNC1"), 0.0)
    assert fw.data_to_send() == frame(b"\x01")
    fw.receive_data(encode("SYNC2"), 0.0)
    (reply,) = decoded(fw, model)
    assert isinstance(reply, Sync2)
    assert (reply.robot_class, reply.subclass_normalized) == (get_model(model).robot_class, model)


def test_handshake_is_strict_about_order():
    fw = firmware()
    fw.receive_data(encode("SYNC2"), 0.0)
    fw.receive_data(encode("SYNC1"), 0.0)
    assert fw.data_to_send() == b""


def test_no_sips_until_open_then_one_per_cycle():
    fw = firmware()
    for cmd in ("SYNC0", "SYNC1", "SYNC2"):
        fw.receive_data(encode(cmd), 0.0)
    fw.data_to_send()
    fw.advance(1.0)
    assert sips(fw) == []
    fw.receive_data(encode("OPEN"), 1.0)
    fw.receive_data(encode("PULSE"), 1.5)
    fw.advance(2.0)
    assert len(sips(fw)) in (10, 11)  # 10 Hz over [1.0, 2.0]


@pytest.mark.parametrize("opened_at", [0.0, 0.004, 1.2345])
def test_the_first_sip_answers_the_open(opened_at):
    """The SIP clock starts at OPEN: a client waiting for the robot's state after OPEN (every
    `status`, `drive`, `sonar-poll`) gets it in the OPEN's reply, not a step later; the next SIP is
    one SIP cycle on."""
    fw = firmware()
    for cmd in ("SYNC0", "SYNC1", "SYNC2"):
        fw.receive_data(encode(cmd), opened_at)
    fw.data_to_send()
    fw.receive_data(encode("OPEN"), opened_at)
    (first,) = sips(fw)
    assert first.motors_enabled is False and first.vel_mm_s == 0
    deadline = fw.next_deadline()
    assert deadline is not None and deadline > opened_at + 0.09
    fw.advance(deadline - 1e-6)
    assert sips(fw) == []


@pytest.mark.parametrize("opened_at", [0.0, 0.004, 1.2345])
def test_the_deadline_is_when_the_next_sip_goes_out_not_before(opened_at):
    """A server sleeps until `next_deadline()`: a deadline with nothing due there would make it
    wake, find nothing, and spin (it did so for a whole step after every OPEN)."""
    fw = firmware()
    for cmd in ("SYNC0", "SYNC1", "SYNC2"):
        fw.receive_data(encode(cmd), opened_at)
    fw.receive_data(encode("OPEN"), opened_at)
    fw.data_to_send()
    for _ in range(3):
        deadline = fw.next_deadline()
        assert deadline is not None and deadline > opened_at
        fw.advance(deadline - 1e-6)
        assert sips(fw) == []
        fw.advance(deadline)
        assert len(sips(fw)) == 1
        opened_at = deadline


def test_watchdog_stops_a_robot_whose_client_went_silent():
    fw = opened()
    fw.receive_data(encode("ENABLE", 1) + encode("VEL", 200), 0.0)
    fw.advance(1.9)
    assert fw.drive.v == pytest.approx(200)
    fw.advance(2.0 + 200 / 300 + 0.1)
    assert fw.drive.v == 0 and any("watchdog" in line for line in fw.log)
    x_stopped = fw.drive.x
    fw.advance(4.0)
    assert fw.drive.x == x_stopped
    fw.receive_data(encode("PULSE"), 4.0)  # the manuals: motion resumes with the next command
    fw.advance(4.5)
    assert fw.drive.v > 0


def test_sip_type_shows_motion_and_control_carries_the_heading_goal():
    fw = opened()
    fw.receive_data(encode("ENABLE", 1) + encode("HEAD", 90), 0.0)
    fw.advance(0.35)
    last = sips(fw)[-1]
    assert last.raw.type == 0x33 and last.raw.control_raw == 1024


def test_polling_sequence_and_only_new_readings():
    fw = opened()
    fw.receive_data(encode("POLLING", bytes([1, 8, 4, 5])), 0.0)
    fw.receive_data(encode("PULSE"), 0.0)
    fw.advance(1.0)
    seen = [i for sip in sips(fw) for i, _ in sip.sonar if i < 8]  # array 1; array 2 keeps its sequence
    assert set(seen) == {0, 7, 3, 4}
    # one disc per 40 ms: about 2.5 readings per 100 ms SIP, in sequence order
    assert seen[:8] == [0, 7, 3, 4, 0, 7, 3, 4]
    assert 24 <= len(seen) <= 26


def test_sonar_off_and_on():
    fw = opened()
    fw.receive_data(encode("SONAR", 0), 0.0)
    fw.advance(0.5)
    last = sips(fw)[-1]
    assert last.sonar == () and last.sonar_arrays == 0
    fw.receive_data(encode("SONAR", 1), 0.5)
    fw.advance(1.0)
    assert sips(fw)[-1].sonar and sips(fw) == []


def test_unknown_and_malformed_packets_are_counted_not_fatal():
    fw = opened()
    fw.receive_data(frame(b"\x10\x01") + b"\xfa\xfb\x06\x0b\x3b\x00\x00\x00\x00" + b"\x00\x13", 0.0)
    assert fw.unknown_commands == 1 and fw.bad_packets >= 1


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_arbitrary_bytes_never_crash_the_firmware(data):
    fw = opened()
    fw.receive_data(data, 0.05)
    fw.advance(0.3)


def test_reset_command_resets_the_controller():
    fw = opened()
    fw.receive_data(encode("RESET"), 0.0)
    assert isinstance(decoded(fw)[-1], Reset)
    assert not fw.is_open


def test_sim_set_pose_moves_the_true_pose_not_odometry():
    fw = opened()
    fw.receive_data(encode("SIM_SET_POSE", 1000, -2000, 90), 0.0)
    fw.advance(0.2)
    assert fw.pose == pytest.approx((1000, -2000, 90))
    assert sips(fw)[-1].x_mm == 0
    fw.receive_data(encode("SIM_STAT", 1), 0.2)
    stat = next(d for d in decoded(fw) if isinstance(d, SimStat))
    assert (stat.true_x, stat.true_y, stat.true_th) == (1000, -2000, 90)


def test_vel2_drives_each_wheel():
    fw = opened()
    fw.receive_data(encode("ENABLE", 1) + encode("VEL2", 10, 10), 0.0)
    fw.advance(1.5)
    last = sips(fw)[-1]
    assert last.lvel_mm_s == pytest.approx(200, abs=2) and last.rvel_mm_s == pytest.approx(200, abs=2)


def test_encoder_and_io_requests():
    fw = opened()
    fw.receive_data(encode("ENCODER", 1) + encode("IOREQUEST", 1), 0.0)
    kinds = {type(d) for d in decoded(fw)}
    assert {Encoder, IoPacket} <= kinds
    fw.receive_data(encode("ENCODER", 2), 0.0)
    fw.advance(0.5)
    after = decoded(fw)
    assert sum(isinstance(d, Encoder) for d in after) == sum(isinstance(d, Sip) for d in after) >= 5


def test_digout_sets_masked_bits():
    fw = opened()
    fw.receive_data(encode("DIGOUT", 0xFF, 0x00) + encode("DIGOUT", 0x01, 0x01), 0.0)
    fw.advance(0.15)
    assert sips(fw)[-1].raw.digout == 0x01


def test_say_is_accepted_and_reported():
    fw = opened()
    fw.receive_data(encode("SAY", bytes([10, 60, 10, 64])), 0.0)
    assert fw.said == [bytes([10, 60, 10, 64])]
    assert any("SAY: 2 tone(s), 400 ms" in line for line in fw.log)


def test_motors_disabled_means_no_motion():
    fw = opened()
    fw.receive_data(encode("VEL", 300), 0.0)
    fw.advance(1.0)
    assert fw.drive.x == 0 and not sips(fw)[-1].motors_enabled


def test_wall_stops_the_robot_with_stall_and_bumper_bits():
    wall = World([Segment(1500, -2000, 1500, 2000)], [], None, "wall")
    fw = opened("peoplebot-sh", wall)
    fw.receive_data(encode("ENABLE", 1) + encode("VEL", 400), 0.0)
    for k in range(1, 80):
        fw.receive_data(encode("PULSE"), k * 0.1)
    fw.advance(8.0)
    last = sips(fw, "peoplebot-sh")[-1]
    assert fw.drive.x == pytest.approx(1500 - fw.radius, abs=10)
    assert last.left_stall and last.right_stall and last.front_bumper_bits == 0x1F


def test_estop_stops_fast_and_ignores_motion_until_still():
    fw = opened()
    fw.receive_data(encode("ENABLE", 1) + encode("VEL", 500), 0.0)
    fw.advance(2.0)
    fw.receive_data(encode("ESTOP"), 2.0)
    fw.receive_data(encode("VEL", 500), 2.01)  # ignored while stopping
    fw.advance(2.4)
    assert fw.drive.v == 0
    assert math.isfinite(fw.drive.x)


@pytest.mark.parametrize("model", ["p3dx", "powerbot", "amigo", "p2dx"])
def test_raw_units_on_the_wire_are_the_models_own(model):
    fw = opened(model)
    fw.receive_data(encode("ENABLE", 1) + encode("MOVE", 1000), 0.0)
    for k in range(1, 80):
        fw.receive_data(encode("PULSE"), k * 0.1)
    fw.advance(8.0)
    last = sips(fw, model)[-1]
    m = get_model(model)
    assert last.x_mm == pytest.approx(1000, abs=2)
    assert last.raw.x_raw == pytest.approx(1000 / m.dist_conv, abs=2)
