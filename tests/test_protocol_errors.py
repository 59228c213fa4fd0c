"""The protocol layer raises its own errors: `LocalProtocolError` when asked for what the session
cannot do, and no class for the peer's garbage, which the parser counts and skips."""

from __future__ import annotations

import ast

import pytest

import arosctl.errors
from arosctl.protocol import errors
from arosctl.protocol import session as s
from arosctl.protocol.commands import encode
from conftest import ROOT


def test_a_command_before_the_session_is_open_is_a_local_protocol_error():
    client = s.ClientSession()
    with pytest.raises(errors.LocalProtocolError, match="cannot send a command while idle"):
        client.send_command(encode("VEL", 100), 0.0)
    client.start(0.0)
    with pytest.raises(errors.LocalProtocolError, match="session already started"):
        client.start(0.0)
    assert client.data_to_send()[0] == encode("SYNC0")  # what was queued before is untouched


def test_the_protocol_raises_no_bare_runtime_error():
    raised = []
    for path in (ROOT / "arosctl" / "protocol").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Raise) and node.exc is not None:
                call = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
                if isinstance(call, ast.Name) and call.id == "RuntimeError":
                    raised.append(f"{path.name}:{node.lineno}")
    assert raised == [f"command_table.py:{_duplicate_check_line()}"]  # an import-time table check, a bug of ours


def _duplicate_check_line() -> int:
    text = (ROOT / "arosctl" / "protocol" / "command_table.py").read_text().splitlines()
    return next(i for i, line in enumerate(text, 1) if 'raise RuntimeError(f"duplicate command name' in line)


def test_there_is_no_error_class_for_the_peers_garbage():
    assert not hasattr(errors, "RemoteProtocolError") and "RemoteProtocolError" not in arosctl.errors.__all__
