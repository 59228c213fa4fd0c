"""What arosctl says is true: which robot, what it did, whether it stopped (seen on the wire)."""

from __future__ import annotations

import json
import os
import signal
import subprocess

import pytest
from test_shell import Terminal
from test_teleop_race import wait_gone

from arosctl.protocol.commands import encode
from conftest import arosctl_exe
from peers import ScriptedRobot

VEL_100 = encode("VEL", 100)
CLOSE = 2
SAFE_TAIL = [encode("VEL", 0), encode("RVEL", 0), encode("ENABLE", 0), encode("CLOSE", 1)]
DRIVE = "drive --enable --vel 100 --for 60"


def wires(peer: ScriptedRobot) -> list[bytes]:
    return [s.wire for s in peer.received]


def after_last(peer: ScriptedRobot, wire: bytes) -> list[bytes]:
    w = wires(peer)
    last = max(i for i, x in enumerate(w) if x == wire)
    return [x for x in w[last + 1:] if x != encode("PULSE")]


# ---- signals: one line, saying what was done ---------------------------------------------------


def _interrupt_batch(args: list[str], sig: signal.Signals) -> tuple[ScriptedRobot, int, str]:
    with ScriptedRobot() as peer:
        proc = subprocess.Popen([*arosctl_exe(), *args, "--port", peer.port], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            proc.stdin.write(DRIVE + "\nstatus\n")
            proc.stdin.close()
            assert peer.wait_until(lambda p: VEL_100 in wires(p), timeout=20)
            os.kill(proc.pid, sig)
            err = proc.stderr.read()
            code = proc.wait(timeout=10)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert peer.wait_until(lambda p: p.received[-1].type == CLOSE, timeout=10)
        assert after_last(peer, VEL_100)[-4:] == SAFE_TAIL
        return peer, code, err


def test_sigint_in_run_and_piped_shell_says_what_was_done():
    for args in (["run", "-"], ["shell"]):
        for sig in (signal.SIGINT, signal.SIGTERM):
            _peer, code, err = _interrupt_batch(args, sig)
            said = [line for line in err.splitlines() if "interrupted" in line]
            assert said == [f"arosctl: interrupted ({sig.name}); the robot was stopped and the session closed"], \
                (args, err)
            assert code == 130 and "Traceback" not in err


def test_ctrl_c_during_a_shell_drive_says_so_and_the_shell_goes_on(tmp_path):
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    with ScriptedRobot() as peer:
        term = Terminal("shell", "--port", peer.port)
        try:
            assert term.wait_for("aros["), term.text()
            term.type(DRIVE + "\r")
            assert peer.wait_until(lambda p: VEL_100 in wires(p), timeout=20)
            term.type("\x03")
            assert term.wait_for("arosctl: interrupted (SIGINT); the robot was stopped"), term.text()
            assert peer.wait_until(lambda p: after_last(p, VEL_100)[-2:] == SAFE_TAIL[:2], timeout=10)
            term.type("get battery_v\r")
            assert term.wait_for("battery_v = 13.0"), term.text()  # the session is still open
            term.type("exit\r")
            assert peer.wait_until(lambda p: p.received[-1].type == CLOSE, timeout=10)
        finally:
            code = term.close()
        assert code == 0


# ---- usage errors: checked before any port is opened --------------------------------------------


class SimProcess:
    """`arosctl sim` on a free TCP port; its log lines (stderr) collected as they come."""

    def __init__(self, *args: str, listen: str = "127.0.0.1:0") -> None:
        import threading

        self.proc = subprocess.Popen([*arosctl_exe(), "sim", "--listen", listen, *args], stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        self.port = self.proc.stdout.readline().strip().removeprefix("tcp://")
        assert self.port, self.proc.stderr.read()
        self.log: list[str] = []
        self._cond = threading.Condition()
        self._reader = threading.Thread(target=self._read, name="arosctl-test-simlog", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stderr:
            with self._cond:
                self.log.append(line.rstrip("\n"))
                self._cond.notify_all()

    def wait_log(self, needle: str, timeout: float = 10.0) -> bool:
        import time

        end = time.monotonic() + timeout
        with self._cond:
            while not any(needle in line for line in self.log):
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
            return True

    def clients(self) -> list[str]:
        with self._cond:
            return [line for line in self.log if "client connected" in line]

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
        self.proc.wait(timeout=10)
        self._reader.join(timeout=5)

    def __enter__(self) -> SimProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


BAD_FORMS = [
    (["sonar-poll", "--sequence", "a,b"], 2),
    (["sonar-poll", "--sequence", "0,99", "--model", "p3dx-sh"], 2),
    (["sonar-poll", "--duration", "inf"], 2),
    (["status", "--model", "nosuchmodel"], 2),
    (["status", "--capture", "/no/such/dir/x.aroslog"], 7),
    (["status", "--baud", "fast"], 2),
    (["status", "--timeout", "nan"], 2),
    (["drive", "--enable", "--vel", "nan", "--for", "1"], 2),
    (["drive", "--enable", "--vel", "inf", "--for", "1"], 2),
    (["drive", "--enable", "--vel", "100", "--for", "nan"], 2),
    (["drive", "--enable", "--vel", "99999", "--for", "1"], 2),
    (["drive", "--enable", "--distance", "-inf"], 2),
    (["send", "VEL", "99999"], 2),
    (["status", "--profile", "nosuch"], 2),
    (["shell", "--profile", "badlimit"], 7),
    (["status", "--profile", "badtimeout"], 7),
    (["shell", "--max-vel", "nan"], 2),
    (["run", "/no/such/script.txt"], 7),
]


def test_bad_arguments_fail_before_any_port_is_opened(tmp_path):
    cfg = tmp_path / "config.toml"
    cfg.write_text('[profiles.badlimit]\nmax_vel = "fast"\n[profiles.badtimeout]\ntimeout = -3\n')
    env = {**os.environ, "AROSCTL_CONFIG": str(cfg)}
    with SimProcess() as sim:
        for args, want in BAD_FORMS:
            r = subprocess.run([*arosctl_exe(), *args, "--port", sim.port], input="status\n", capture_output=True,
                               text=True, timeout=30, env=env)
            assert r.returncode == want, (args, r.stderr)
            lines = r.stderr.strip().splitlines()
            assert lines and lines[0].startswith("arosctl: error: ") and "Traceback" not in r.stderr, (args, r.stderr)
            assert not any("link " in line for line in lines), (args, r.stderr)
        # The simulator logs every client: a good command shows up, the bad ones never did.
        ok = subprocess.run([*arosctl_exe(), "status", "--port", sim.port], capture_output=True, text=True,
                            timeout=30, env=env)
        assert ok.returncode == 0, ok.stderr
        assert sim.wait_log("client disconnected")
        assert len(sim.clients()) == 1, sim.log


SIM_URL_MISTAKES = [("sim://nosuch", 2, "unknown robot model 'nosuch'"),
                    ("sim://p3dx?start=abc", 2, "bad start pose 'abc'"),
                    ("sim://p3dx?bogus=1", 2, "unknown sim:// option(s): bogus"),
                    ("sim://p3dx?map=/no/such.map", 7, "cannot read map /no/such.map")]


def test_a_sim_url_mistake_is_the_first_and_only_thing_said(tmp_path):
    """`sync` said `arosctl: syncing` before it found out that the sim:// port named no robot."""
    for url, want, message in SIM_URL_MISTAKES:
        r = subprocess.run([*arosctl_exe(), "sync", "--port", url], capture_output=True, text=True, timeout=30)
        assert r.returncode == want, (url, r.stderr)
        assert r.stderr.splitlines()[0] == f"arosctl: error: {message}" + (": No such file or directory"
                                                                           if want == 7 else ""), (url, r.stderr)
        assert r.stdout == ""


def test_a_shell_connect_to_a_port_that_cannot_be_right_keeps_the_robot_it_has():
    with SimProcess() as sim:
        r = _shell("--keep-going", "--port", sim.port, stdin="connect sim://nosuch\nstatus --json\n")
        assert r.returncode == 2, r.stderr
        said = r.stderr.splitlines()
        assert "arosctl: error: <stdin>:1: unknown robot model 'nosuch'" in said, r.stderr
        assert not any("disconnected" in line for line in said[: said.index(
            "arosctl: error: <stdin>:1: unknown robot model 'nosuch'")]), r.stderr
        assert json.loads(r.stdout)["link"]["port"] == f"tcp://{sim.port}", r.stdout  # still on the robot it had
        assert sim.wait_log("client disconnected") and len(sim.clients()) == 1


def test_an_unexpected_exception_is_an_internal_error_not_a_robot_error(monkeypatch, capsys):
    from arosctl.cli.main import main
    from arosctl.runtime.robot import LiveRobot

    def broken(self, timeout=5.0):
        raise AssertionError("ident is None")

    monkeypatch.setattr(LiveRobot, "connect", broken)
    with ScriptedRobot() as peer:
        code = main(["status", "--port", peer.port])
    err = capsys.readouterr().err.splitlines()
    assert code == 1
    assert err[-2] == "arosctl: error: internal error, please report: AssertionError: ident is None"
    assert "--debug" in err[-1]


# ---- one client per simulated robot ------------------------------------------------------------


def test_a_second_client_is_told_at_once_that_the_robot_is_busy(capsys):
    import re
    import time

    from arosctl.cli.main import main

    with SimProcess() as sim:
        holder = subprocess.Popen([*arosctl_exe(), "shell", "--port", sim.port], stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            holder.stdin.write("wait 60\n")
            holder.stdin.flush()
            assert sim.wait_log("OPEN: servers started"), sim.log
            held_by = re.search(r"client connected from (\S+)", sim.clients()[0]).group(1)
            t0 = time.monotonic()
            code = main(["status", "--port", sim.port, "--timeout", "5"])
            took = time.monotonic() - t0
            err = capsys.readouterr().err
            assert code == 3, err
            assert f"arosctl: error: robot busy: another client holds {held_by}" in err.splitlines()
            assert took < 1.0  # not the handshake timeout (5 s) it used to wait
            assert sim.wait_log("robot 1 busy: refused 127.0.0.1:")
            assert holder.poll() is None  # the holder's session goes on undisturbed
        finally:
            holder.stdin.close()
            holder.kill()
            holder.wait(timeout=10)


# ---- the shell never talks to a robot nobody chose -----------------------------------------------


def _decoy() -> SimProcess:
    """A second simulator where auto-detection would look first: 127.0.0.1:8101, which no other
    test uses meanwhile (their xdist group); skipped if something else on this machine holds it."""
    try:
        return SimProcess(listen="127.0.0.1:8101")
    except AssertionError:
        pytest.skip("127.0.0.1:8101 is taken here (run the tests in a private network namespace)")


def _shell(*args: str, stdin: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*arosctl_exe(), "shell", *args], input=stdin, capture_output=True, text=True, timeout=60)


def _said_not_connected(err: str) -> bool:
    """The error line (a batch puts the line's place, `<stdin>:2: `, before the message)."""
    return any(line.startswith("arosctl: error: ") and line.endswith("not connected (use 'connect [PORT]')")
               for line in err.splitlines())


@pytest.mark.xdist_group("localhost-8101")  # the usual port: one test at a time uses it
def test_after_disconnect_robot_commands_fail_and_nothing_is_auto_detected():
    with _decoy() as decoy, SimProcess() as chosen:
        r = _shell("--port", "sim://p3at-sh", stdin="disconnect\ndrive --enable --distance 200\nstatus\n")
        assert r.returncode == 2, r.stderr
        assert _said_not_connected(r.stderr), r.stderr
        assert "auto-detected" not in r.stderr and r.stdout == ""
        # Commands that need no robot still work while disconnected; `connect` goes back to the start port.
        r = _shell("--port", chosen.port, stdin="disconnect\nsend -n VEL 100\nget battery_v\n")
        assert r.returncode == 2 and "FA FB 06 0B 3B 64 00 6F 3B" in r.stdout, r.stderr
        assert _said_not_connected(r.stderr), r.stderr
        r = _shell("--port", chosen.port, stdin="disconnect\nconnect\nsync --json\n")
        assert r.returncode == 0, r.stderr
        assert f'"link":"tcp://{chosen.port}"' in r.stdout.replace(" ", "")
        assert chosen.wait_log("client disconnected") and len(chosen.clients()) == 3
        assert decoy.clients() == []


@pytest.mark.xdist_group("localhost-8101")  # the usual port: one test at a time uses it
def test_with_no_port_at_all_the_shell_auto_detects_once_and_says_so_even_quietly():
    with _decoy() as decoy:
        r = _shell("--offline", "-q", stdin="connect\ndisconnect\nconnect\nsync --json\n")
        assert r.returncode == 0, r.stderr
        said = [line for line in r.stderr.splitlines() if "auto-detected" in line]
        assert said == ["arosctl: link tcp://localhost:8101 (auto-detected)"], r.stderr  # the 2nd connect: no guess
        assert '"link":"tcp://localhost:8101"' in r.stdout.replace(" ", "")
        assert decoy.wait_log("client disconnected") and len(decoy.clients()) == 2


# ---- after the link is lost, nothing old is shown as current -------------------------------------


def _run_until_lost(port: str, lose) -> subprocess.CompletedProcess[str]:
    """`status; wait 30; status` through `run`; `lose()` once the first status is out."""
    proc = subprocess.Popen([*arosctl_exe(), "run", "--port", port, "-"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        proc.stdin.write("status\nwait 30\nstatus\n")
        proc.stdin.close()
        first = proc.stdout.readline()
        assert first.startswith("SIP "), proc.stderr.read()
        lose()
        out, err = proc.stdout.read(), proc.stderr.read()
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    return subprocess.CompletedProcess(proc.args, proc.returncode, first + out, err)


def test_kill_9_of_the_simulator_in_run_exits_5_and_says_no_stop_was_sent():
    sim = SimProcess()
    try:
        r = _run_until_lost(sim.port, lambda: (sim.proc.kill(), sim.proc.wait()))
    finally:
        sim.close()
    assert r.returncode == 5, r.stderr
    assert r.stdout.count("SIP ") == 1  # the last SIP before the loss is never printed again
    lines = r.stderr.splitlines()
    assert "arosctl: link lost: could not send stop; the robot's watchdog stops it within 2 s" in lines, r.stderr
    assert not any("stopped and the session closed" in line for line in lines)


def test_a_silent_robot_gets_the_stop_and_is_told_it_was_not_confirmed():
    with ScriptedRobot() as peer:
        def fall_silent():
            peer.mute = True
            peer.lost_at = len(peer.received)

        r = _run_until_lost(peer.port, fall_silent)
        assert r.returncode == 5, r.stderr
        assert r.stdout.count("SIP ") == 1
        assert "arosctl: link lost: stop sent, not confirmed; the robot's watchdog stops it within 2 s" in \
            r.stderr.splitlines(), r.stderr
        after = [s.wire for s in peer.received[peer.lost_at:] if s.wire != encode("PULSE")]
        assert after == [encode("VEL", 0), encode("RVEL", 0), encode("CLOSE", 1)]  # on the wire, no status poll


LOADED_S = 60.0  # a wait that only fails on a machine that never got there (a load of 5 takes its time)


def test_pty_shell_after_kill_9_shows_the_loss_and_status_exits_5(tmp_path):
    # Every screen is waited for, never read at once after another: on a loaded machine the
    # dashboard's lines are drawn one redraw apart.
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    sim = SimProcess()
    term = Terminal("shell", "--port", sim.port, cols=140)
    try:
        assert term.wait_for("link ok", LOADED_S), term.report()
        sim.proc.kill()
        sim.proc.wait()
        for shown in (" s ago: 127.0.0.1", "LINK LOST ", "SIP  0.0 Hz"):
            assert term.wait_for(shown, LOADED_S), (shown, term.report())
        term.type("status\r")
        for said in ("arosctl: error: link lost", "could not send stop; the robot's watchdog stops it within 2 s",
                     "aros[disconnected]>"):
            assert term.wait_for(said, LOADED_S), (said, term.report())
        assert "SIP x=" not in term.text()  # the old SIP was not printed as the robot's state
        term.type("exit\r")
    finally:
        code = term.close(timeout=LOADED_S)
        sim.close()
    assert code == 0


# ---- teleop: Space is the panic stop, and the limits are conservative -------------------------


ESTOP = encode("ESTOP")
PANIC = [ESTOP, encode("VEL", 0), encode("RVEL", 0)]
GOING = [encode("VEL", 100), encode("RVEL", 0)]
UP = "\x1b[A"


def motion(peer: ScriptedRobot, since: int = 0) -> list[bytes]:
    return [s.wire for s in peer.received[since:] if s.type in (11, 21, 55)]


def _teleop(peer: ScriptedRobot, tmp_path, *args: str) -> Terminal:
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    term = Terminal("shell", "--port", peer.port, *args, cols=140, rows=40)
    assert term.wait_for(f"aros[p3dx-sh@{peer.port}]>"), term.text()
    term.type("teleop\r")
    assert term.wait_for("TELEOP ["), term.text()
    term.type("e")
    assert peer.wait_until(lambda p: encode("ENABLE", 1) in wires(p), timeout=10)
    return term


def test_space_esc_and_ctrl_c_in_teleop_send_estop_and_zero_the_set_points(tmp_path):
    with ScriptedRobot() as peer:
        term = _teleop(peer, tmp_path, "--latched")
        try:
            for leave in (" ", "\x1b", "\x03"):
                start = len(peer.received)
                term.type(UP + UP)
                assert peer.wait_until(lambda p, start=start: motion(p, start)[-2:] == GOING, timeout=10), \
                    motion(peer, start)
                mark = len(peer.received)
                term.type(leave)
                assert peer.wait_until(lambda p, mark=mark: motion(p, mark)[:3] == PANIC, timeout=10), \
                    (repr(leave), motion(peer, mark), term.text())
                if leave != " ":
                    assert term.wait_for("left teleop"), term.text()
                    term.type("\x0c")  # Ctrl-L at the prompt: a clean screen for the next round
                    assert wait_gone(term, "left teleop"), term.text()
                    term.type("teleop\r")
                    assert term.wait_for("TELEOP ["), term.text()
            term.type("\x1b")
            term.type("exit\r")
            assert peer.wait_until(lambda p: p.received[-1].type == CLOSE, timeout=10)
        finally:
            term.close()
        assert peer.firmware.drive.v == 0


def test_the_deadman_stops_at_normal_deceleration(tmp_path):
    with ScriptedRobot() as peer:
        term = _teleop(peer, tmp_path)
        try:
            mark = len(peer.received)
            term.type(UP)
            assert peer.wait_until(lambda p: encode("VEL", 50) in motion(p, mark), timeout=10)
            assert peer.wait_until(lambda p: motion(p, mark)[-2:] == [encode("VEL", 0), encode("RVEL", 0)],
                                   timeout=10)
            assert ESTOP not in motion(peer, mark)  # no key any more is no emergency
            term.type("\x1b")
            term.type("exit\r")
        finally:
            term.close()


def test_teleop_limits_default_to_400_mm_s_and_24_deg_s_and_never_exceed_config(tmp_path):
    for args, shown, top in ((), "(max 400, 24)", 400), (("--max-vel", "600", "--max-rvel", "40"), "(max 600, 40)",
                                                       600), (("--max-vel", "99999"), "(max 2200, 24)", None):
        with ScriptedRobot() as peer:
            term = _teleop(peer, tmp_path, "--latched", *args)
            try:
                assert term.wait_for(shown), (args, term.text())
                if top is not None:
                    term.type(UP * (top // 50 + 3))
                    assert peer.wait_until(lambda p, top=top: encode("VEL", top) in motion(p), timeout=10)
                    term.type("\x1b")
                    assert term.wait_for("left teleop"), term.text()
                    assert encode("VEL", top + 50) not in motion(peer), args
                else:
                    term.type("\x1b")
                term.type("exit\r")
            finally:
                term.close()
