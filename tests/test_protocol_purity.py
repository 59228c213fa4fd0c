"""`arosctl/protocol/` must stay sans-IO: no module in it may import an I/O or clock module."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import arosctl.protocol

FORBIDDEN = {"serial", "socket", "threading", "asyncio", "time", "select", "selectors", "subprocess",
             "multiprocessing", "logging", "signal", "os", "io", "pty", "termios", "prompt_toolkit", "rich",
             "typer", "click", "datetime", "random"}
PACKAGE = Path(arosctl.protocol.__file__).parent
MODULES = sorted(PACKAGE.glob("*.py"))


def imported_roots(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
            if node.module.startswith("arosctl") and not node.module.startswith("arosctl.protocol"):
                roots.add("arosctl-above-protocol")
    return roots


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.name)
def test_protocol_module_imports_no_io(path):
    bad = imported_roots(path) & (FORBIDDEN | {"arosctl-above-protocol"})
    assert not bad, f"{path.name} imports {sorted(bad)}"


def test_the_check_itself_catches_an_io_import(tmp_path):
    sample = tmp_path / "bad.py"
    sample.write_text("import socket\nfrom time import monotonic\n")
    assert {"socket", "time"} <= imported_roots(sample)
