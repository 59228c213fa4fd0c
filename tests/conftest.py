"""Shared fixtures: where the vectors and captures are, and a guard against leaked threads."""

from __future__ import annotations

import json
import os
import shutil
import signal
import sys
import threading
from pathlib import Path

import pytest

# A suite started in the background by a script (`pytest &`) inherits SIGINT ignored, and so would
# every program it starts: the Ctrl-C tests would see no Ctrl-C. Handled here, the programs the
# tests start get SIGINT back at its default.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

ROOT = Path(__file__).resolve().parent.parent
SHARED = Path(os.environ.get("AROSCTL_SHARED") or ROOT.parent / "shared")  # beside the checkout
LOCAL = ROOT / "tests" / "data"


def data_dir(name: str) -> Path:
    """`../shared/NAME` when it is there (CI, developers), else the copy in tests/data."""
    shared = SHARED / name
    return shared if shared.is_dir() else LOCAL / name


VECTORS = data_dir("vectors")
CAPTURES = data_dir("captures")
MAPS = SHARED / "maps"


def load_vectors(name: str) -> dict:
    return json.loads((VECTORS / name).read_text())


def arosctl_exe() -> list[str]:
    exe = shutil.which("arosctl", path=os.path.dirname(sys.executable))
    return [exe] if exe else [sys.executable, "-m", "arosctl"]


@pytest.fixture(autouse=True)
def no_leaked_threads():
    """Fail a test that leaves a thread of ours running (every long-running piece must stop)."""
    before = set(threading.enumerate())
    yield
    for t in threading.enumerate():
        if t not in before and t.name.startswith("arosctl"):
            t.join(timeout=2.0)
    leaked = [t for t in threading.enumerate() if t not in before and t.is_alive() and t.name.startswith("arosctl")]
    assert not leaked, f"threads left running: {[t.name for t in leaked]}"
