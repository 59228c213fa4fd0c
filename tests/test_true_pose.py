"""A simulator's true pose beside odometry: SIMSTAT with every SIP, decoded, shown and kept.

From arosctl's own simulator (`status`, its JSON, the API), from AMRISim's SIMSTAT bytes as they
were recorded (`h_simstat_amrisim_p3dx.aroslog`, whose true heading is not normalised), and with
a simulated odometry error, where the two poses must drift apart."""

from __future__ import annotations

import json
import math
import subprocess

import pytest

import arosctl
from arosctl.io.reader import open_records
from arosctl.io.records import capture_events
from arosctl.protocol import session as s
from arosctl.protocol.packet import Packet
from arosctl.protocol.sim_status import normal_heading, odometry_origin
from conftest import CAPTURES, MAPS, arosctl_exe

AMRISIM_SIMSTAT = CAPTURES / "h_simstat_amrisim_p3dx.aroslog"


def test_status_shows_the_true_pose_of_arosctls_simulator_beside_odometry():
    r = subprocess.run([*arosctl_exe(), "status", "--port", "sim://p3dx?start=1500,-700,30"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "SIP x=0 y=0 mm th=0.0°" in r.stdout  # odometry starts at its own origin
    assert "true x=1500 y=-700 mm th=30.0°" in r.stdout  # where the simulator put the robot


def test_status_json_has_true_pose_and_none_without_a_simulator_answer():
    r = subprocess.run([*arosctl_exe(), "status", "--json", "--port", "sim://p3dx?start=1500,-700,-120"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    status = json.loads(r.stdout)
    assert status["true_pose"] == {"x_mm": 1500.0, "y_mm": -700.0, "th_deg": -120.0}
    assert status["pose"]["x_mm"] == 0.0


def test_the_api_keeps_the_true_pose_and_a_capture_records_the_simstats(tmp_path):
    capture = tmp_path / "c.aroslog"
    with arosctl.connect("sim://p3dx?start=1000,2000,90", capture=capture) as robot:
        robot.enable_motors()
        robot.drive(500)
        true = robot.true_pose
        assert true is not None
        assert true.x_mm == pytest.approx(1000, abs=15) and true.y_mm == pytest.approx(2500, abs=30)
        assert true.th_deg == pytest.approx(90, abs=2)
    kinds = {type(c.packet).__name__ for c in arosctl.read_capture(capture)}
    assert "SimStat" in kinds
    sent = [c.packet.name for c in arosctl.read_capture(capture) if c.direction == "tx"]
    assert "SIM_STAT" in sent


def test_amrisims_recorded_simstats_give_its_true_pose_heading_normalised():
    """AMRISim reads the Dock's -91.9 as radians: its SIMSTAT says -5265°, i.e. facing 135°."""
    session = s.ClientSession()
    session.start(0.0)
    poses = []
    for ev in capture_events(open_records(str(AMRISIM_SIMSTAT))):
        if ev.direction == "rx" and isinstance(ev.item, Packet):
            session.receive_data(ev.item.wire, 0.0)
            if ev.item.type == 0x62:
                poses.append(session.true_pose)
    assert session.is_simulator
    first, last = poses[0], poses[-1]
    assert (first.x_mm, first.y_mm) == (-2822, -2937)
    assert first.th_deg == 135.0  # -5265 + 15 turns
    assert (last.x_mm, last.y_mm) == (-3242, -2509)
    assert last.th_deg == pytest.approx(normal_heading(-5221)) == 179.0
    assert all(-180 <= p.th_deg < 180 for p in poses)
    # Odometry says (600, 0, 45°): the true path is the same drive seen from the Dock.
    odo = session.odometry.pose
    assert (round(odo.x_mm), round(odo.y_mm), round(odo.th_deg)) == (600, 0, 45)
    origin = odometry_origin(last, odo.x_mm, odo.y_mm, odo.th_deg)
    assert math.dist((origin.x_mm, origin.y_mm), (first.x_mm, first.y_mm)) < 15
    assert origin.th_deg == pytest.approx(first.th_deg, abs=1.5)


def test_a_session_asks_a_simulator_and_no_real_robot_for_simstats():
    session = s.ClientSession()
    session.start(0.0)
    sent: list[str] = []
    for ev in capture_events(open_records(str(AMRISIM_SIMSTAT))):
        if ev.direction == "rx" and isinstance(ev.item, Packet):
            sent += s.commands_of(session.receive_data(ev.item.wire, 0.0))
        if session.connected:
            break
    assert sent.count("SIM_STAT") == 1


@pytest.mark.parametrize("name,asked", [("MobileSim", True), ("arosctl-sim", True), ("Pioneer", False)])
def test_a_robot_is_asked_for_simstats_only_when_it_is_a_simulator(name, asked):
    from arosctl.protocol.packet import frame
    from arosctl.protocol.server_packets import encode_sync2

    session = s.ClientSession(s.SessionOptions(request_config=False))  # no CONFIG: known by name alone
    sent = s.commands_of(session.start(0.0))
    for reply in (frame(b"\x00"), frame(b"\x01"), encode_sync2(name, "Pioneer", "p3dx")):
        sent += s.commands_of(session.receive_data(reply, 0.0))
    assert session.connected
    assert ("SIM_STAT" in sent) is asked
    assert session.true_pose is None


@pytest.mark.parametrize("error,apart", [("0,0,0", False), ("0.015,0.04,0.04", True)])  # within the motions' tolerances
def test_with_odometry_error_the_two_poses_drift_apart(error, apart):
    with arosctl.connect(f"sim://p3dx?start=-1000,0,30&odometry_error={error}") as robot:
        robot.enable_motors()
        robot.drive(1200)
        robot.turn(90)
        robot.drive(800)
        true, odo = robot.true_pose, robot.pose
        assert true is not None and odo is not None
        origin = (-1000.0, 0.0, 30.0)  # where the odometry frame started, on the simulator's map
        c, sn = math.cos(math.radians(origin[2])), math.sin(math.radians(origin[2]))
        odo_on_map = (origin[0] + c * odo.x_mm - sn * odo.y_mm, origin[1] + sn * odo.x_mm + c * odo.y_mm)
        off = math.dist(odo_on_map, (true.x_mm, true.y_mm))
        turn_off = abs(normal_heading(odo.th_deg + origin[2] - true.th_deg))
    if apart:
        assert off > 50 or turn_off > 3
    else:
        assert off < 15 and turn_off < 1.5


@pytest.mark.skipif(not (MAPS / "triangle.map").exists(), reason="../shared/maps/triangle.map is not here")
def test_the_simulator_names_its_map_file_at_open():
    with arosctl.connect(f"sim://p3dx?map={MAPS / 'triangle.map'}") as robot:
        robot.sip  # noqa: B018 - connected: OPEN was answered
        assert robot._rt.session.simulator.map_file == str((MAPS / "triangle.map").resolve())
