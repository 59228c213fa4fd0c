"""`view map` with a simulator: the robot at its true pose, the true path beside odometry's (in its
own colour once they differ), the simulator's own map without --map, and a planned route drawn."""

from __future__ import annotations

import math

import pytest

from arosctl.runtime.connect import ConnectSettings, start_robot
from arosctl.ui.mapview import for_session
from conftest import MAPS


def _styles(view) -> set[str]:
    return {str(span.style) for span in view.render(100, 40).spans}


def test_the_view_places_the_robot_by_its_true_pose_even_from_outside_the_map():
    with start_robot(ConnectSettings(port="sim://p3dx?start=outside"), lambda _m: None) as robot:
        robot.wait_for_sip(timeout=2)
        view = for_session(robot)
        try:
            robot.wait_for_sip(timeout=2, newer_than=robot.sip_count)
            robot.wait_for_sip(timeout=2, newer_than=robot.sip_count)
            true = robot.true_pose
            assert true is not None and true.x_mm == -7000  # 2 m beyond the built-in room's left edge
            assert view.true_placed
            assert (view.pose.x, view.pose.y) == (pytest.approx(-7000, abs=1), pytest.approx(true.y_mm, abs=1))
        finally:
            view.close()


def test_with_odometry_error_both_paths_show_in_two_colours():
    with start_robot(ConnectSettings(port="sim://p3dx?speed=4&odometry_error=0.015,0.05,0.04"), lambda _m: None) as robot:
        view = for_session(robot)
        try:
            from arosctl.runtime.motion import Goal, perform

            robot.enable_motors()
            perform(robot, Goal.distance(1500))
            perform(robot, Goal.turn(90))
            perform(robot, Goal.distance(1000))
            assert view.true_path and view.path
            end_true, end_odometry = view.true_path[-1], view.path[-1]
            assert math.dist(end_true, end_odometry) > 100  # they drifted apart
            assert (view.pose.x, view.pose.y) == pytest.approx(end_true, abs=30)  # the robot drawn where it is
            view.set_span(6)
            assert {"green", "magenta"} <= _styles(view)
        finally:
            view.close()


@pytest.mark.skipif(not (MAPS / "triangle.map").exists(), reason="../shared/maps/triangle.map is not here")
def test_over_tcp_the_view_takes_the_simulators_map_and_draws_a_planned_route():
    from arosctl.runtime.goto import plan
    from arosctl.runtime.placement import map_frame, note_route
    from arosctl.sim.clock import SimClock
    from arosctl.sim.factory import SimSpec, make_robot
    from arosctl.sim.server import SimServer

    server = SimServer(SimClock())
    sim = make_robot(SimSpec("p3dx", map_file=str(MAPS / "triangle.map"), start=(5000, 4500, 90)), now=0.0)
    ep = server.add_tcp(sim, "127.0.0.1", 0)
    with server, start_robot(ConnectSettings(port=f"tcp://{ep.label}"), lambda _m: None) as robot:
        robot.wait_for_sip(timeout=2)
        view = for_session(robot)  # no --map: the one the simulator named at OPEN
        try:
            assert view.walls is not None and len(view.walls.lines) == 9
            frame = map_frame(robot)
            assert frame is not None and frame.source == "true pose"
            assert frame.origin == pytest.approx((5000, 4500, 90), abs=1)
            route = plan(robot, 2500, 0, frame)
            note_route(robot, route.waypoints)
            assert "blue" in _styles(view)
        finally:
            view.close()


def test_the_dashboards_position_view_shows_the_true_pose_beside_odometry():
    from arosctl.ui.dashboard import Dashboard
    from arosctl.ui.render_ansi import render_ansi

    with start_robot(ConnectSettings(port="sim://p3dx?start=1234,-567,45"), lambda _m: None) as robot:
        board = Dashboard(robot)
        try:
            from arosctl.runtime.placement import wait_for_true_pose

            assert wait_for_true_pose(robot) is not None
            robot.wait_for_sip(timeout=2, newer_than=robot.sip_count)
            board.view = "position"
            text = render_ansi(board.render(100, 20), 100, color=False)
            odometry = next(line for line in text.splitlines() if "odometry" in line)
            true = next(line for line in text.splitlines() if line.lstrip().startswith("true"))
            assert odometry.split()[1:4] == ["0", "0", "0.0"]
            assert true.split()[1:4] == ["1234", "-567", "45.0"]
        finally:
            board.close()
