"""The shell: teleop keys and the dashboard headless, the real program in a pty, piped input."""

from __future__ import annotations

import os
import pty
import select
import signal
import subprocess
import tempfile
import threading
import time

import pyte
import pytest
from prompt_toolkit.input import create_pipe_input
from prompt_toolkit.output import DummyOutput

from arosctl.links.resolve import open_link, parse_port
from arosctl.protocol.commands import encode
from arosctl.protocol.session import SessionOptions
from arosctl.runtime.robot import LiveRobot
from arosctl.ui.dashboard import Dashboard
from arosctl.ui.render_ansi import render_ansi
from arosctl.ui.teleop import TeleopController, TeleopLimits, run_teleop
from conftest import arosctl_exe
from peers import ScriptedRobot

UP, DOWN, LEFT, RIGHT, ESC = "\x1b[A", "\x1b[B", "\x1b[D", "\x1b[C", "\x1b"


def vel_packets(peer: ScriptedRobot) -> list[bytes]:
    return [s.wire for s in peer.received if s.type in (11, 21)]


@pytest.fixture
def robot_and_peer():
    with ScriptedRobot() as peer:
        robot = LiveRobot(open_link(parse_port(peer.port)), SessionOptions())
        robot.connect(timeout=3)
        try:
            yield robot, peer
        finally:
            robot.close()


def drive_keys(robot, peer, script, *, deadman=0.6, latched=False, ros=False):
    """Run the teleop screen headless; `script(send)` types keys from another thread."""
    board = Dashboard(robot)
    controller = TeleopController(robot.send, TeleopLimits(500, 60), deadman_s=deadman, latched=latched, ros=ros)
    with create_pipe_input() as inp:
        def typist():
            script(inp.send_text)
        t = threading.Thread(target=typist, name="arosctl-test-typist")
        t.start()
        run_teleop(robot, board, controller, input=inp, output=DummyOutput())
        t.join(timeout=5)
    board.close()
    return controller


def test_arrows_send_vel_and_rvel_and_space_stops(robot_and_peer):
    robot, peer = robot_and_peer

    def keys(send):
        send("e")
        for k in (UP, UP, LEFT):
            send(k)
        assert peer.wait_until(lambda p: encode("RVEL", 10) in vel_packets(p), timeout=10)
        send(" ")
        assert peer.wait_until(lambda p: vel_packets(p)[-2:] == [encode("VEL", 0), encode("RVEL", 0)], timeout=10)
        send(DOWN)
        send(RIGHT)
        assert peer.wait_until(lambda p: encode("RVEL", -10) in vel_packets(p), timeout=10)
        send(ESC)

    drive_keys(robot, peer, keys, latched=True)
    sent = vel_packets(peer)
    assert sent[:6] == [encode("VEL", 50), encode("RVEL", 0), encode("VEL", 100), encode("RVEL", 0),
                        encode("VEL", 100), encode("RVEL", 10)]
    assert encode("VEL", -50) in sent
    # Esc leaves teleop stopped: the last motion commands are zeros.
    assert peer.wait_until(lambda p: vel_packets(p)[-2:] == [encode("VEL", 0), encode("RVEL", 0)], timeout=10)
    assert encode("ENABLE", 1) in [s.wire for s in peer.received]


def test_a_bug_under_a_key_ends_teleop_with_the_robot_stopped_not_behind_press_enter(robot_and_peer):
    """An exception under a key was left to prompt-toolkit, which printed it and waited for Enter:
    the screen stood still, with the robot at its last speed."""
    robot, peer = robot_and_peer
    board = Dashboard(robot)
    failed_once: list[str] = []

    def send(name: str, *args):
        if name == "VEL" and args and args[0] != 0 and not failed_once:
            failed_once.append(name)
            raise RuntimeError("a bug under the key")
        return robot.send(name, *args)

    controller = TeleopController(send, TeleopLimits(500, 60), deadman_s=5.0)
    ended = threading.Event()
    needed_enter: list[bool] = []
    with create_pipe_input() as inp:
        def typist():
            inp.send_text("e")
            inp.send_text(UP)
            if not ended.wait(10):  # it waits for Enter: give it one, and leave, so that the test ends
                needed_enter.append(True)
                inp.send_text("\r")
                inp.send_text(ESC)

        t = threading.Thread(target=typist, name="arosctl-test-typist")
        t.start()
        try:
            with pytest.raises(RuntimeError, match="a bug under the key"):
                run_teleop(robot, board, controller, input=inp, output=DummyOutput())
        finally:
            ended.set()
            t.join(timeout=5)
            board.close()
    assert not needed_enter
    assert peer.wait_until(lambda p: [s.type for s in p.received][-3:] == [55, 11, 21], timeout=5), \
        [s.wire.hex(" ") for s in peer.received[-5:]]  # ESTOP, VEL 0, RVEL 0


def test_deadman_stops_the_robot_when_keys_cease(robot_and_peer):
    robot, peer = robot_and_peer
    stamps = {}

    def keys(send):
        send(UP)
        assert peer.wait_until(lambda p: encode("VEL", 50) in vel_packets(p), timeout=10)
        assert peer.wait_until(lambda p: vel_packets(p)[-2:] == [encode("VEL", 0), encode("RVEL", 0)], timeout=10)
        # when the robot received them, not when this thread got round to looking
        seen = [s for s in peer.received if s.type in (11, 21)]
        stamps["key"] = next(s.t for s in seen if s.wire == encode("VEL", 50))
        stamps["stop"] = next(s.t for s in seen if s.wire == encode("VEL", 0) and s.t > stamps["key"])
        send(ESC)

    drive_keys(robot, peer, keys, deadman=0.6)
    assert 0.5 <= stamps["stop"] - stamps["key"] <= 1.0


def test_limits_clamp_every_command(robot_and_peer):
    robot, peer = robot_and_peer

    def keys(send):
        for _ in range(15):
            send(UP)
        assert peer.wait_until(lambda p: len(vel_packets(p)) >= 30, timeout=10)
        send(ESC)

    drive_keys(robot, peer, keys, latched=True)
    speeds = [s.wire for s in peer.received if s.type == 11]
    assert encode("VEL", 500) in speeds and encode("VEL", 550) not in speeds


def test_ros_layout_keys(robot_and_peer):
    robot, peer = robot_and_peer

    def keys(send):
        send("i")
        assert peer.wait_until(lambda p: encode("VEL", 300) in vel_packets(p), timeout=10)
        send("j")
        assert peer.wait_until(lambda p: encode("RVEL", 30) in vel_packets(p), timeout=10)
        send("k")
        send(ESC)

    drive_keys(robot, peer, keys, latched=True, ros=True)
    assert encode("VEL", 300) in vel_packets(peer)


def test_dashboard_shows_the_simulators_pose_and_sonar(robot_and_peer):
    robot, _peer = robot_and_peer
    board = Dashboard(robot)
    try:
        robot.send("SIM_SET_POSE", 0, 0, 0)
        robot.enable_motors()
        robot.send("MOVE", 300)
        robot.wait_for_sip(lambda s: s.x_mm > 250 and not s.moving, timeout=6)
        robot.wait_for_sip(timeout=1)
        text = render_ansi(board.render(100), 100, color=False)
        sip = robot.latest_sip
        assert f"{robot.pose.x_mm:.0f}" in text and "MOTORS ON" in text
        some_index, _some_range = sip.sonar[0]
        assert str(board.sonar[some_index][0]) in text
        board.view = "sonar"
        assert " angle " in render_ansi(board.render(80), 80, color=False)
        board.view = "config"
        assert "watchdog" in render_ansi(board.render(80), 80, color=False)
    finally:
        board.close()


def test_dashboard_fits_80_by_24(robot_and_peer):
    robot, _ = robot_and_peer
    board = Dashboard(robot)
    try:
        robot.wait_for_sip(timeout=2)
        text = render_ansi(board.render(80, 24), 80, color=False)
        lines = text.splitlines()
        assert len(lines) <= 12 and all(len(line) <= 80 for line in lines)
    finally:
        board.close()


# ---- the real program ---------------------------------------------------------------------------


STACKDUMP = os.path.join(os.path.dirname(os.path.abspath(__file__)), "stackdump")


def _read_text(path: str) -> str:
    try:
        with open(path, errors="replace") as f:
            return f.read()
    except OSError:
        return ""


class _AnsweringScreen(pyte.Screen):
    """A screen that answers cursor-position requests, as a real terminal does."""

    reply = None

    def write_process_input(self, data: str) -> None:
        if self.reply is not None:
            self.reply(data)


class Terminal:
    """`arosctl shell` on a pty, read through a VT100 emulator."""

    def __init__(self, *args: str, cols: int = 100, rows: int = 30) -> None:
        self.screen = _AnsweringScreen(cols, rows)
        self.stream = pyte.ByteStream(self.screen)
        fd, self._stacks = tempfile.mkstemp(prefix="arosctl-stacks-", suffix=".txt")
        os.close(fd)
        self.pid, self.fd = pty.fork()
        self.screen.reply = lambda data: os.write(self.fd, data.encode())
        if self.pid == 0:
            os.environ["COLUMNS"], os.environ["LINES"] = str(cols), str(rows)
            os.environ["AROSCTL_TEST_STACKS"] = self._stacks
            os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [STACKDUMP, os.environ.get("PYTHONPATH")]))
            os.environ["AROSCTL_HISTORY"] = os.environ.get("AROSCTL_TEST_HISTORY", "/tmp/arosctl-test-history")
            os.execv(arosctl_exe()[0], [*arosctl_exe(), *args])
        import fcntl
        import struct
        import termios

        fcntl.ioctl(self.fd, termios.TIOCSWINSZ, struct.pack("HHHH", rows, cols, 0, 0))
        self._lock = threading.Condition()
        self._open = True
        self._reader = threading.Thread(target=self._read, name="arosctl-test-terminal", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        """Like a terminal window, always reading what the program writes."""
        while self._open:
            ready, _, _ = select.select([self.fd], [], [], 0.05)
            if not ready:
                continue
            try:
                data = os.read(self.fd, 65536)
            except OSError:
                return
            if not data:
                return
            with self._lock:
                self.stream.feed(data)
                self._lock.notify_all()

    def text(self) -> str:
        with self._lock:
            return "\n".join(self.screen.display)

    def report(self) -> str:
        """The screen, and where each of the program's threads stands: what a failed wait says."""
        screen = self.text()
        try:
            os.kill(self.pid, signal.SIGUSR1)
        except ProcessLookupError:
            return screen
        end = time.monotonic() + 5
        while time.monotonic() < end and "Thread 0x" not in _read_text(self._stacks):
            time.sleep(0.05)
        return f"{screen}\n---- the program's threads ----\n{_read_text(self._stacks)}"

    def wait_for(self, needle: str, timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        with self._lock:
            while needle not in "\n".join(self.screen.display):
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._lock.wait(left)
            return True

    def wait_for_raw_mode(self, timeout: float = 10.0) -> bool:
        """Wait until the program has the terminal in raw mode (a prompt reading keys, not the line
        discipline turning Ctrl-C into SIGINT)."""
        import termios

        end = time.monotonic() + timeout
        while termios.tcgetattr(self.fd)[3] & termios.ISIG:
            if time.monotonic() > end:
                return False
            time.sleep(0.02)
        return True

    def type(self, text: str) -> None:
        os.write(self.fd, text.encode())

    def close(self, timeout: float = 10.0) -> int:
        end = time.monotonic() + timeout
        while True:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                break
            if time.monotonic() > end:  # a hung program must fail the test, not hang it
                os.kill(self.pid, signal.SIGKILL)
                _, status = os.waitpid(self.pid, 0)
                break
            time.sleep(0.05)
        self._open = False
        self._reader.join(timeout=2)
        try:
            os.close(self.fd)
        except OSError:
            pass
        try:
            os.unlink(self._stacks)
        except OSError:
            pass
        return os.waitstatus_to_exitcode(status)


def shell_at_prompt(tmp_path, port: str = "sim://", *args: str) -> Terminal:
    """`arosctl shell --port PORT` on a 120x40 pty, with a history of its own, once its prompt is up."""
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    term = Terminal("shell", "--port", port, *args, cols=120, rows=40)
    if not term.wait_for("]>", timeout=30):
        term.close()
        raise AssertionError(f"no prompt:\n{term.text()}")
    return term


def test_pty_shell_screen_teleop_and_sighup_stops_the_robot(tmp_path):
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    with ScriptedRobot() as peer:
        # Latched, so that a loaded machine's slow redraw cannot race the deadman (tested headless above).
        term = Terminal("shell", "--port", peer.port, "--latched")
        try:
            assert term.wait_for(f"aros[p3dx-sh@{peer.port}]>"), term.text()
            assert term.wait_for("SIP"), term.text()  # the dashboard is drawn under the prompt
            term.type("get battery_v\r")
            assert term.wait_for("battery_v = 13.0"), term.text()
            term.type("teleop\r")
            assert term.wait_for("TELEOP"), term.text()
            term.type("e")
            term.type(UP)
            term.type(UP)
            assert peer.wait_until(lambda p: encode("VEL", 100) in vel_packets(p), timeout=10)
            assert term.wait_for("vel +100 mm/s"), term.text()
            term.type(" ")
            assert term.wait_for("stopped"), term.text()
            term.type(UP)
            assert peer.wait_until(lambda p: vel_packets(p)[-2:] == [encode("VEL", 50), encode("RVEL", 0)], timeout=10)
            os.kill(term.pid, signal.SIGHUP)  # the terminal goes away (ssh dropped)
            assert peer.wait_until(lambda p: p.received and p.received[-1].type == 2, timeout=10), \
                ([s.wire.hex(" ") for s in peer.received[-8:]], term.text())
        finally:
            code = term.close()
        wires = [s.wire for s in peer.received]
        last_go = max(i for i, w in enumerate(wires) if w == encode("VEL", 50))
        tail = [w for w in wires[last_go + 1:] if w != encode("PULSE")]
        assert tail[-4:] == [encode("VEL", 0), encode("RVEL", 0), encode("ENABLE", 0), encode("CLOSE", 1)]
        assert code == 130


def test_pty_shell_exit_word_closes_cleanly(tmp_path):
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    with ScriptedRobot() as peer:
        term = Terminal("shell", "--port", peer.port)
        try:
            assert term.wait_for("aros["), term.text()
            term.type("view sonar\r")
            assert term.wait_for(" angle "), term.text()
            term.type("exit\r")
            assert peer.wait_until(lambda p: p.received and p.received[-1].type == 2, timeout=10)
        finally:
            code = term.close()
        assert code == 0
        assert (tmp_path / "history").read_text().count("view sonar") == 1


def test_piped_input_runs_commands_with_no_escape_codes():
    with ScriptedRobot() as peer:
        r = subprocess.run([*arosctl_exe(), "shell", "--port", peer.port], input="status --json\nget battery_v\n",
                           capture_output=True, text=True, timeout=30)
        assert r.returncode == 0, r.stderr
        assert "\x1b" not in r.stdout
        assert '"type":"sip"' in r.stdout and "battery_v = 13.0" in r.stdout
        assert peer.received[-1].type == 2  # closed cleanly


def test_piped_input_exit_code_is_the_first_failure():
    with ScriptedRobot() as peer:
        r = subprocess.run([*arosctl_exe(), "shell", "--port", peer.port], input="send VEL 99999\nstatus\n",
                           capture_output=True, text=True, timeout=30)
        assert r.returncode == 2 and r.stdout == ""
        r = subprocess.run([*arosctl_exe(), "shell", "--port", peer.port, "--cmd", "get battery_v; exit 3"],
                           input="", capture_output=True, text=True, timeout=30)
        assert r.returncode == 3 and "battery_v" in r.stdout


def test_completion_offers_commands_protocol_names_views_and_fields():
    from prompt_toolkit.document import Document

    from arosctl.cli.shell import Shell, ShellCompleter

    comp = ShellCompleter(Shell.__new__(Shell))

    def complete(text):
        return [c.text for c in comp.get_completions(Document(text), None)]

    assert "sonar-poll" in complete("so") and "teleop" in complete("tel")
    assert "VEL2" in complete("send VE")
    assert complete("view so") == ["sonar"]
    assert "battery_v" in complete("get batt")
    assert "--enable" in complete("drive --en")
    offered = complete("drive --")  # not the options every line refuses: it runs on the shell's session
    assert "--distance" in offered and not {"--port", "--baud", "--model", "--capture", "--profile"} & set(offered)


def test_pty_shell_ctrl_c_stops_then_twice_exits(tmp_path):
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    with ScriptedRobot() as peer:
        term = Terminal("shell", "--port", peer.port)
        try:
            assert term.wait_for("aros["), term.text()
            term.type("\x03")
            assert term.wait_for("Ctrl-C again to exit"), term.text()
            assert peer.wait_until(lambda p: vel_packets(p)[-2:] == [encode("VEL", 0), encode("RVEL", 0)], timeout=10)
            # The second Ctrl-C is a key for the prompt only once the prompt is reading keys again;
            # before that the line discipline makes it a SIGINT (exit 130, tested elsewhere).
            assert term.wait_for_raw_mode(), term.text()
            term.type("\x03")
            assert peer.wait_until(lambda p: p.received and p.received[-1].type == 2, timeout=10)
        finally:
            code = term.close()
        assert code == 0


def test_pty_shell_link_loss_closes_the_session(tmp_path):
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    with ScriptedRobot() as peer:
        term = Terminal("shell", "--port", peer.port)
        try:
            assert term.wait_for("aros["), term.text()
            peer.mute = True  # the robot falls silent
            assert term.wait_for("LINK LOST", timeout=10), term.text()
            term.type("\r")
            assert term.wait_for("aros[disconnected]>", timeout=10), term.text()
            assert peer.wait_until(lambda p: p.received and p.received[-1].type == 2, timeout=10)  # CLOSE went out
            term.type("exit\r")
        finally:
            code = term.close()
        assert code == 0


def test_a_profile_sets_teleop_limits(tmp_path, monkeypatch):
    cfg = tmp_path / "config.toml"
    cfg.write_text('[profiles.gentle]\nmax_vel = 250\nmax_rvel = 20\n')
    monkeypatch.setenv("AROSCTL_CONFIG", str(cfg))
    from arosctl.cli.options import Connection

    conn = Connection(port=None, baud=None, model=None, timeout=None, capture=None, verbose=0, quiet=True,
                      debug=False, profile="gentle")
    assert conn.limits == {"max_vel": 250.0, "max_rvel": 20.0}

    class FakeRobot:
        config = None

        class model:
            max_vel_mm_s, max_rvel_deg_s = 2200, 500

    lim = TeleopLimits.for_robot(FakeRobot, conn.limits["max_vel"], conn.limits["max_rvel"])
    assert (lim.max_vel, lim.max_rvel) == (250, 20)


@pytest.mark.parametrize("port", ["sim://p3at-sh", "sim://?start=0,0,90"])
def test_the_prompt_names_a_simulator_as_sim(tmp_path, port):
    os.environ["AROSCTL_TEST_HISTORY"] = str(tmp_path / "history")
    model = "p3at-sh" if "p3at" in port else "p3dx-sh"
    term = Terminal("shell", "--port", port)
    try:
        assert term.wait_for(f"aros[{model}@sim]>", timeout=30), term.text()
        term.type("exit\r")
    finally:
        code = term.close()
    assert code == 0
