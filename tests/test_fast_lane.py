"""The fast lane (no Typer) prints exactly what the full app prints, for every form it takes."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from conftest import arosctl_exe, load_vectors

SIP = load_vectors("sips.json")["motor_sips"][0]["hex"]
CASES = [
    [], ["--version"], ["--help"],
    ["send", "--dry-run", "VEL", "-200"], ["send", "-n", "VEL2", "10", "-10"], ["send", "VEL", "100", "--dry-run"],
    ["send", "--dry-run", "--json", "SAY", "10,60,10,64"], ["send", "--dry-run", "--aria-string", "TTY2", "Hello"],
    ["send", "--dry-run", "SYNC0"], ["send", "--dry-run", "--", "VEL", "-5"], ["send", "--dry-run", "VEL", "-0x10"],
    ["send", "--dry-run", "VEL", "-32768"], ["send", "--dry-run", "NOSUCH"], ["send", "--dry-run", "ENABLE"],
    ["decode", SIP], ["decode", "--json", SIP], ["decode", "--model", "p2dx", "--json", SIP],
    ["decode", "--model=amigo-sh", SIP], ["decode", "--dir", "tx", "FA FB 06 0B 1B C8 00 D3 1B"],
    ["decode", "FA FB 03 00 00 01"], ["decode", "zz"], ["decode", "--model", "nosuch", SIP], ["decode", "--dir=up", SIP],
    ["decode", "13 37", "FA FB 03 00 00 00"],
]


def run(args: list[str], fast: bool) -> tuple[int, str, str]:
    env = {**os.environ, "COLUMNS": "100"}
    env.pop("AROSCTL_NO_FAST", None)
    if not fast:
        env["AROSCTL_NO_FAST"] = "1"
    r = subprocess.run([*arosctl_exe(), *args], capture_output=True, text=True, env=env, timeout=60)
    return r.returncode, r.stdout, r.stderr


@pytest.mark.parametrize("args", CASES, ids=lambda a: " ".join(a)[:50])
def test_fast_lane_matches_the_full_app(args):
    assert run(args, fast=True) == run(args, fast=False)


def test_fast_lane_does_not_import_typer():
    code = ("import sys; from arosctl.cli.fast import try_fast; rc = try_fast(['send', '--dry-run', 'VEL', '1']); "
            "print('RC', rc, 'typer' in sys.modules, 'serial' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert "RC 0 False False" in r.stdout, r.stdout + r.stderr
