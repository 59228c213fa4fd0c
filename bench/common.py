"""What every benchmark returns, and small helpers for timing commands."""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

BIN = Path(sys.executable).parent
AROSCTL = str(BIN / "arosctl") if (BIN / "arosctl").exists() else None


@dataclass
class Row:
    name: str
    value: float
    unit: str
    target: str = ""
    baseline: str = ""
    ok: bool | None = None


def arosctl_cmd(*args: str) -> list[str]:
    return [AROSCTL, *args] if AROSCTL else [sys.executable, "-m", "arosctl", *args]


def compile_package() -> None:
    """Byte-compile arosctl first, as pip does on install: start-up is measured as users see it
    (an environment may set PYTHONDONTWRITEBYTECODE, which would make every run compile)."""
    import compileall

    import arosctl

    compileall.compile_dir(str(Path(arosctl.__file__).parent), quiet=1)


def time_command(cmd: list[str], runs: int, stdin: str | None = None) -> list[float]:
    times = []
    env = {**os.environ, "COLUMNS": "100"}
    subprocess.run(cmd, input=stdin, capture_output=True, text=True, env=env, check=False)  # warm the caches
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, input=stdin, capture_output=True, text=True, env=env, check=False)
        times.append(time.perf_counter() - t0)
    return times


def median(values: list[float]) -> float:
    return statistics.median(values)


def p99(values: list[float]) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(0.99 * (len(ordered) - 1)))]
