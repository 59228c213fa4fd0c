"""Smaller things the vendor's simulator does: `Sim.BoxObstacle` cairns are solid boxes, and
SIMSTAT reports simulated odometry error (flag and rates)."""

from __future__ import annotations

import math

import pytest

from arosctl.maps import parse_map as read_map
from arosctl.protocol.commands import encode
from arosctl.protocol.decode import decode_packet
from arosctl.protocol.models import get_model
from arosctl.protocol.packet import packets_in
from arosctl.protocol.server_packets import SimLaserExtended, SimStat
from arosctl.protocol.sip import Sip
from arosctl.sim.factory import SimSpec, make_robot, parse_odometry_error
from arosctl.sim.firmware import SIMSTAT_ODOM_ERROR, SimFirmware, SimOptions
from arosctl.sim.world import parse_map

BOX_MAP = """2D-Map
Cairn: RobotHome 0 0 0 "" ICON "Home"
Cairn: Sim.BoxObstacle 0 0 0 "" ICON "" 1500 -250 2000 250
Cairn: Sim.BoxObstacle 5000 0 90 "" ICON "turned" -100 -200 100 200
LINES
-3000 -3000 8000 -3000
"""


def opened(fw: SimFirmware) -> SimFirmware:
    for cmd in ("SYNC0", "SYNC1", "SYNC2"):
        fw.receive_data(encode(cmd), 0.0)
    fw.receive_data(encode("OPEN", 1), 0.0)
    fw.data_to_send()
    return fw


def decoded(fw: SimFirmware) -> list:
    return [decode_packet(p, fw.model) for p in packets_in(fw.data_to_send())]


def test_box_obstacles_are_read_with_their_pose():
    m = read_map(BOX_MAP.splitlines(), "boxes.map")
    assert m.boxes[0] == [(1500, -250), (2000, -250), (2000, 250), (1500, 250)]
    turned = m.boxes[1]  # 200 × 400 mm, turned 90° about (5000, 0): 400 wide in x, 200 in y
    xs, ys = [p[0] for p in turned], [p[1] for p in turned]
    assert (min(xs), max(xs), min(ys), max(ys)) == pytest.approx((4800, 5200, -100, 100))


def test_a_box_obstacle_stops_the_robot_and_the_laser_sees_it():
    world = parse_map(BOX_MAP.splitlines(), "boxes.map")
    fw = opened(make_robot(SimSpec(model="peoplebot-sh"), 0.0, world))
    fw.receive_data(encode("SIM_LRF_ENABLE", 2), 0.0)
    fw.advance(0.5)
    ahead = [r.range for p in decoded(fw) if isinstance(p, SimLaserExtended) and p.first_index == 64
             for r in p.readings][90 - 64]
    laser_x = 21  # peoplebot-sh's laser mount
    assert ahead == 1500 - laser_x
    fw.receive_data(encode("ENABLE", 1) + encode("VEL", 400), 0.5)
    for k in range(1, 60):
        fw.receive_data(encode("PULSE"), 0.5 + k * 0.1)
    sips = [p for p in decoded(fw) if isinstance(p, Sip)]
    assert fw.pose[0] == pytest.approx(1500 - fw.radius, abs=10)
    assert sips[-1].left_stall and sips[-1].front_bumper_bits


def test_simstat_reports_simulated_odometry_error():
    fw = opened(SimFirmware(get_model("p3dx-sh"), parse_map(BOX_MAP.splitlines()), seed=1,
                            options=SimOptions(odometry_error=(0.1, 0.0, 0.05))))
    fw.receive_data(encode("ENABLE", 1) + encode("RVEL", 0) + encode("MOVE", 1000), 0.0)
    for k in range(1, 60):
        fw.receive_data(encode("PULSE"), k * 0.1)
    fw.receive_data(encode("SIM_STAT", 1), 6.0)
    packets = decoded(fw)
    (stat,) = [p for p in packets if isinstance(p, SimStat)]
    assert stat.flags & SIMSTAT_ODOM_ERROR
    assert (stat.odom_err_x_e7, stat.odom_err_y_e7, stat.odom_err_th_e7) == (1_000_000, 0, 500_000)
    assert stat.true_x == pytest.approx(1000, abs=2)  # the robot went where it was told…
    sip = [p for p in packets if isinstance(p, Sip)][-1]
    assert sip.x_mm == pytest.approx(1100, abs=3)  # …and its odometry believes it went 10 % further


def test_no_odometry_error_no_flag():
    fw = opened(SimFirmware(get_model("p3dx-sh"), parse_map(BOX_MAP.splitlines()), seed=1))
    fw.receive_data(encode("SIM_STAT", 1), 0.1)
    (stat,) = [p for p in decoded(fw) if isinstance(p, SimStat)]
    assert not stat.flags & SIMSTAT_ODOM_ERROR and stat.odom_err_x_e7 == 0


def test_odometry_error_option_is_checked():
    assert parse_odometry_error("0.01,0,-0.02") == (0.01, 0.0, -0.02)
    from arosctl.errors import BadArgument

    for bad in ("0.1,0.2", "a,b,c", "2,0,0", "nan,0,0"):
        with pytest.raises(BadArgument):
            parse_odometry_error(bad)
    assert math.isfinite(parse_odometry_error(None)[0])
