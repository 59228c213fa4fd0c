"""The runtime's lifecycle is one state and one fact (`Life`, the link's death) beside the
session's phase, changed in one method under the lock: checked from the source, as
test_layers.py checks the session's phase, and then on a live robot."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from arosctl.cli.session import close_outcome
from arosctl.errors import LinkLost
from arosctl.links.base import LinkClosed
from arosctl.links.resolve import open_link, parse_port
from arosctl.protocol.commands import encode
from arosctl.runtime.robot import Life, LiveRobot
from peers import ScriptedRobot

ROBOT = Path(__file__).resolve().parent.parent / "arosctl" / "runtime" / "robot.py"
LIFECYCLE = {"_life", "_link_dead", "_lost", "_lost_at", "_refused"}
ALL_MODULES = sorted((ROBOT.parent.parent).rglob("*.py"))


def assignments(tree: ast.AST, names: set[str]) -> list[tuple[int, str, str]]:
    """(line, function, attribute) for every `x.NAME = …` / `x.NAME += …` (tuples too)."""
    found: list[tuple[int, str, str]] = []

    def targets_of(node: ast.AST) -> list[ast.expr]:
        if isinstance(node, ast.Assign):
            return [t for target in node.targets for t in (target.elts if isinstance(target, ast.Tuple) else [target])]
        if isinstance(node, ast.AugAssign | ast.AnnAssign):
            return [node.target]
        return []

    def visit(node: ast.AST, fn: str) -> None:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            fn = node.name
        found.extend((t.lineno, fn, t.attr) for t in targets_of(node)
                     if isinstance(t, ast.Attribute) and t.attr in names)
        for child in ast.iter_child_nodes(node):
            visit(child, fn)

    visit(tree, "<module>")
    return found


def test_no_lifecycle_field_is_assigned_outside_its_one_method():
    inside = assignments(ast.parse(ROBOT.read_text()), LIFECYCLE)
    outside = [f"{line} in {fn}: {attr}" for line, fn, attr in inside if fn not in ("__init__", "_change")]
    assert not outside, "the runtime's lifecycle changes only in LiveRobot._change; assigned at " + ", ".join(outside)
    assert {attr for _l, fn, attr in inside if fn == "_change"} == LIFECYCLE
    elsewhere = [f"{p.name}:{line}" for p in ALL_MODULES if p != ROBOT
                 for line, _fn, _a in assignments(ast.parse(p.read_text()), {"_life", "_link_dead", "_lost"})]
    assert not elsewhere, elsewhere
    assert assignments(ast.parse("def f(r):\n    r._life, x = 1, 2\n"), LIFECYCLE) == [(2, "f", "_life")]


def test_the_one_method_changes_the_lifecycle_under_the_lock():
    tree = ast.parse(ROBOT.read_text())
    change = next(n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == "_change")
    body = [n for n in change.body if not (isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant))]
    assert len(body) == 1 and isinstance(body[0], ast.With), "the whole of _change is one `with` of the lock"
    lock = body[0].items[0].context_expr
    assert isinstance(lock, ast.Attribute) and lock.attr == "_changed"


def test_a_closed_robot_refuses_everything_and_a_second_close_does_nothing():
    with ScriptedRobot() as peer:
        robot = LiveRobot(open_link(parse_port(peer.port)))
        robot.connect(timeout=5)
        assert robot.life is Life.OPEN
        robot.close()
        assert robot.life is Life.CLOSED and robot.close_sent and robot.stop_sent
        sent = len(peer.received)
        robot.close()
        with pytest.raises(LinkLost, match="the session is closed"):
            robot.send("VEL", 100)
        assert robot.halt() is False
        assert len(peer.received) == sent


class CloseRefused:
    """A link that fails at the CLOSE packet (a cable pulled at that moment): what came before went."""

    def __init__(self, inner) -> None:
        self.inner = inner

    def __getattr__(self, name: str):
        return getattr(self.inner, name)

    def write(self, data: bytes) -> None:
        if data == encode("CLOSE", 1):
            raise LinkClosed("the cable was pulled")
        self.inner.write(data)


def test_the_close_line_says_what_was_recorded_not_what_was_meant():
    with ScriptedRobot() as peer:
        robot = LiveRobot(CloseRefused(open_link(parse_port(peer.port))))  # type: ignore[arg-type]
        robot.connect(timeout=5)
        robot.close()
        assert robot.life is Life.CLOSED and robot.stop_sent and not robot.close_sent
        assert close_outcome(robot) == "the robot was stopped; the session was not closed (no CLOSE sent)"
        assert encode("CLOSE", 1) not in [x.wire for x in peer.received]
