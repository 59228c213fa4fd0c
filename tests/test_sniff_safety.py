"""Live traffic commands leave the robot safe and say the truth: an interrupted replay to a robot."""

from __future__ import annotations

import json
import os
import signal
import subprocess

import pytest
from test_trust import SimProcess

from conftest import arosctl_exe


def run(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*arosctl_exe(), *args], capture_output=True, text=True, timeout=timeout, env=os.environ)


def popen(*args: str, stdout=subprocess.PIPE) -> subprocess.Popen[str]:
    return subprocess.Popen([*arosctl_exe(), *args], stdout=stdout, stderr=subprocess.PIPE, text=True)


def ended(proc: subprocess.Popen[str] | None) -> None:
    if proc is not None and proc.poll() is None:
        proc.kill()
        proc.communicate(timeout=10)


# ---- an interrupted replay ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def driving_capture(tmp_path_factory):
    cap = tmp_path_factory.mktemp("replay") / "drive.aroslog"
    r = run("drive", "--port", "sim://", "--enable", "--vel", "300", "--for", "4", "--capture", str(cap))
    assert r.returncode == 0, r.stderr
    return cap


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_an_interrupted_replay_says_it_stopped_the_robot(driving_capture, sig):
    with SimProcess() as sim:
        replay = popen("replay", str(driving_capture), "--to", sim.port, "--json")
        try:
            while True:  # until the recorded VEL 300 has gone out
                line = replay.stdout.readline()
                assert line, replay.stderr.read()
                o = json.loads(line)
                if o["dir"] == "tx" and o.get("name") == "VEL" and o.get("arg") == 300:
                    break
            assert sim.wait_log("motors enabled"), sim.log
            replay.send_signal(getattr(signal, sig))
            _out, err = replay.communicate(timeout=15)
            assert sim.wait_log("motors disabled") and sim.wait_log("CLOSE: session ended"), sim.log
        finally:
            ended(replay)
    assert replay.returncode == 130, err
    assert f"arosctl: interrupted ({sig}); the robot was stopped and the session closed" in err.splitlines(), err
