"""Bad input is a usage error wherever it is typed: on the command line, in a script, in the shell.

Each check drives the real command line. A usage error is exit 2 with one line that names the bad
word, refused before any port is opened (the robot peer sees no byte), and `run --check` refuses
it too. Errors writing the output are one line and exit 7 in both lanes, never a traceback.
"""

from __future__ import annotations

import os
import subprocess

import pytest

from conftest import CAPTURES, MAPS, arosctl_exe
from peers import ScriptedRobot


def arosctl(*args: str, stdin: str | None = None, fast: bool = True, **kw) -> subprocess.CompletedProcess:
    env = {**os.environ, "COLUMNS": "100"}
    env.pop("AROSCTL_NO_FAST", None)
    if not fast:
        env["AROSCTL_NO_FAST"] = "1"
    kw.setdefault("stdout", subprocess.PIPE)
    return subprocess.run([*arosctl_exe(), *args], input=stdin, stderr=subprocess.PIPE, text=True, env=env,
                          timeout=60, **kw)


def assert_usage(r: subprocess.CompletedProcess, *words: str) -> None:
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "internal error" not in r.stderr and "Traceback" not in r.stderr, r.stderr
    for w in words:
        assert w in r.stderr, (w, r.stderr)


# ---- a tone's duration must be a finite number ---------------------------------------------------

BAD_TONES = ["C5:nan", "C5:inf", "C5:-inf", "rest:nan", "200:inf", "inf:60", "1e400:60"]


@pytest.mark.parametrize("tone", BAD_TONES)
def test_a_non_finite_tone_is_a_usage_error_in_a_dry_run(tone):
    assert_usage(arosctl("say", "--dry-run", tone), "arosctl: error: ")


@pytest.mark.parametrize("tone", ["C5:nan", "C5:inf", "C5:-inf"])
def test_a_non_finite_tone_is_refused_before_the_port_opens(tone):
    with ScriptedRobot() as peer:
        r = arosctl("say", "--port", peer.port, tone)
        assert_usage(r, f"bad tone '{tone}'")
        assert not peer.received  # nothing was sent: not even SYNC0


def test_a_non_finite_tone_in_a_script_names_its_line(tmp_path):
    script = tmp_path / "tune.txt"
    script.write_text("say C4:100\nsay C5:nan\n")
    with ScriptedRobot() as peer:
        r = arosctl("run", "--port", peer.port, str(script))
        assert_usage(r, f"{script}:2: bad tone 'C5:nan'")
        assert not peer.received  # the check refused the script before connecting
    assert_usage(arosctl("run", "--check", str(script)), f"{script}:2: bad tone 'C5:nan'")


def test_a_non_finite_tone_in_the_shell_is_a_usage_error():
    r = arosctl("shell", "--port", "sim://", stdin="say C5:inf\n")
    assert_usage(r, "<stdin>:1: bad tone 'C5:inf'")


# ---- exit codes of scripts and the shell are 0…255 -----------------------------------------------


@pytest.mark.parametrize("code", ["256", "300", "-1", "abc", "1 2"])
def test_an_exit_code_that_no_process_can_have_is_a_usage_error(code, tmp_path):
    r = arosctl("run", "--port", "sim://", "-", stdin=f"exit {code}\n")
    assert_usage(r, "<stdin>:1: ", "exit")
    script = tmp_path / "s.txt"
    script.write_text(f"status\nexit {code}\n")
    assert_usage(arosctl("run", "--check", str(script)), f"{script}:2: ")


def test_an_exit_code_in_range_is_the_exit_status():
    assert arosctl("run", "--port", "sim://", "-", stdin="exit 255\n").returncode == 255
    assert arosctl("run", "--port", "sim://", "-", stdin="exit 3\nstatus\n").returncode == 3
    assert arosctl("run", "--port", "sim://", "-", stdin="exit\n").returncode == 0


@pytest.mark.parametrize("code", ["256", "300"])
def test_the_shell_refuses_an_exit_code_out_of_range(code):
    r = arosctl("shell", "--port", "sim://", stdin=f"exit {code}\n")
    assert_usage(r, f"<stdin>:1: exit {code}: the exit code must be a number 0…255")
    assert arosctl("shell", "--port", "sim://", stdin="exit 7\n").returncode == 7


# ---- decode: an unknown --option is no hex ------------------------------------------------------

FRAME = "FA FB 03 00 00 00"


@pytest.mark.parametrize("fast", [True, False], ids=["fast lane", "full app"])
@pytest.mark.parametrize(("option", "suggestion"), [("--dead", None), ("--bogus", None), ("--jsno", "--json"),
                                                    ("--mdoel", "--model")])
def test_decode_refuses_an_unknown_option_as_every_command_does(option, suggestion, fast):
    r = arosctl("decode", option, FRAME, fast=fast)
    assert_usage(r, f"No such option: {option}")
    assert (f"did you mean {suggestion}?" in r.stderr) if suggestion else ("did you mean" not in r.stderr)
    assert r.stdout == "" and "skipped" not in r.stderr and "bad hex" not in r.stderr
    other = arosctl("status", "--port", "sim://", option, fast=fast)
    assert other.stderr.splitlines()[0] == r.stderr.splitlines()[0]  # the same line as the others


@pytest.mark.parametrize("fast", [True, False], ids=["fast lane", "full app"])
def test_decode_still_reads_its_documented_inputs(fast):
    assert arosctl("decode", FRAME, fast=fast).stdout == "SYNC0 echo\n"
    assert arosctl("decode", "FA-FB-03-00-00-00", fast=fast).stdout == "SYNC0 echo\n"
    assert arosctl("decode", "-", stdin=FRAME + "\n", fast=fast).stdout == "SYNC0 echo\n"
    assert arosctl("decode", "--", "--" + FRAME, fast=fast).stdout == "SYNC0 echo\n"  # after --, words are data


def test_run_check_refuses_an_unknown_decode_option(tmp_path):
    script = tmp_path / "s.txt"
    script.write_text(f"decode --dead '{FRAME}'\n")
    assert_usage(arosctl("run", "--check", str(script)), f"{script}:1: No such option: --dead")


# ---- options that contradict each other, or do nothing -------------------------------------------


def test_sonar_poll_takes_one_output_format(tmp_path):
    with ScriptedRobot() as peer:
        r = arosctl("sonar-poll", "--port", peer.port, "--csv", "--json", "--once")
        assert_usage(r, "--csv and --json")
        assert r.stdout == "" and not peer.received
    script = tmp_path / "s.txt"
    script.write_text("sonar-poll --once --csv --json\n")
    assert_usage(arosctl("run", "--check", str(script)), f"{script}:1: --csv and --json")


def test_status_count_goes_with_watch(tmp_path):
    with ScriptedRobot() as peer:
        r = arosctl("status", "--port", peer.port, "--count", "3")
        assert_usage(r, "--count 3 goes with --watch")
        assert r.stdout == "" and not peer.received
    script = tmp_path / "s.txt"
    script.write_text("status -n 2\n")
    assert_usage(arosctl("run", "--check", str(script)), f"{script}:1: --count 2 goes with --watch")
    r = arosctl("status", "--port", "sim://", "--watch", "--count", "2", "--json")
    assert r.returncode == 0 and len(r.stdout.splitlines()) == 2


# ---- plot: finite times, and a pose as sim --start takes it --------------------------------------


@pytest.mark.parametrize("option", [("--from", "nan"), ("--to", "inf"), ("--from", "inf"), ("--to", "nan")])
def test_plot_refuses_non_finite_times(option, tmp_path):
    out = tmp_path / "p.svg"
    r = arosctl("plot", str(CAPTURES / "a_simpleConnect_p3dx.aroslog"), "-o", str(out), *option)
    assert_usage(r, f"{option[0]}: {option[1]} is not a finite number")
    assert not out.exists()


@pytest.mark.skipif(not (MAPS / "AMROffice.map").exists(), reason="the shared maps are not beside this checkout")
@pytest.mark.parametrize("start", ["nan,0,0", "0,inf,0", "1,2", "1,2,3,4"])
def test_plot_refuses_a_start_pose_that_sim_refuses(start, tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "p.svg"
    args = ["--map", str(MAPS / "AMROffice.map"), "--start", start]
    r = arosctl("plot", str(CAPTURES / "a_simpleConnect_p3dx.aroslog"), "-o", str(out), *args)
    assert_usage(r, f"bad start pose '{start}'")
    assert not out.exists()
    assert_usage(arosctl("sim", *args, "--listen", "127.0.0.1:0"), f"bad start pose '{start}'")
    ok = arosctl("plot", str(CAPTURES / "a_simpleConnect_p3dx.aroslog"), "-o", str(out), "-q", "--map",
                 str(MAPS / "AMROffice.map"), "--start", "1000,2000,90")
    assert ok.returncode == 0, ok.stderr
    assert out.exists()


# ---- completion of command names in any case -----------------------------------------------------


def complete(words: str, cword: int) -> list[str]:
    env = {**os.environ, "COMP_WORDS": words, "COMP_CWORD": str(cword), "_AROSCTL_COMPLETE": "complete_bash"}
    return subprocess.run(arosctl_exe(), env=env, capture_output=True, text=True, timeout=30).stdout.split()


def test_command_names_complete_in_the_case_typed():
    assert complete("arosctl send VE", 2) == ["VEL", "VEL2"]
    assert complete("arosctl send ve", 2) == ["vel", "vel2"]  # send takes any case
    assert arosctl("send", "--dry-run", "vel2", "1", "1").returncode == 0
    assert "SONAR" in complete("arosctl send so", 2) or "sonar" in complete("arosctl send so", 2)


# ---- output that cannot be written ---------------------------------------------------------------

NO_SPACE = "arosctl: error: cannot write the output: No space left on device\n"


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full here")
@pytest.mark.parametrize("fast", [True, False], ids=["fast lane", "full app"])
@pytest.mark.parametrize("args", [["decode", FRAME], ["decode", "--json", FRAME], ["send", "--dry-run", "VEL", "1"],
                                  ["--version"], ["--help"], ["decode", "--help"]], ids=" ".join)
def test_a_full_disk_is_one_line_and_exit_7_in_both_lanes(args, fast):
    with open("/dev/full", "w") as full:
        r = arosctl(*args, fast=fast, stdout=full)
    assert (r.returncode, r.stderr) == (7, NO_SPACE)


@pytest.mark.parametrize("fast", [True, False], ids=["fast lane", "full app"])
@pytest.mark.parametrize("args", [["decode", FRAME], ["--help"], ["status", "--help"]], ids=" ".join)
def test_a_closed_stdout_is_one_line_and_exit_7(args, fast):
    r = arosctl(*args, fast=fast, stdout=subprocess.DEVNULL, preexec_fn=lambda: os.close(1))
    assert (r.returncode, r.stderr) == (7, "arosctl: error: cannot write the output: stdout is closed\n")


CLOSE = 2


@pytest.mark.parametrize("to", ["closed", "full"])
def test_a_robot_command_that_cannot_write_stops_the_robot_and_closes_the_session(to):
    if to == "full" and not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    with ScriptedRobot() as peer, open("/dev/full" if to == "full" else os.devnull, "w") as sink:
        kw = {"stdout": sink} if to == "full" else {"stdout": subprocess.DEVNULL, "preexec_fn": lambda: os.close(1)}
        r = arosctl("status", "--port", peer.port, **kw)
        assert r.returncode == 7, r.stderr
        assert "Traceback" not in r.stderr and "internal error" not in r.stderr
        assert r.stderr.splitlines()[-1].startswith("arosctl: error: cannot write the output: ")
        assert peer.wait_until(lambda p: p.received and p.received[-1].type == CLOSE, timeout=10)


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full here")
def test_a_capture_that_cannot_be_written_is_exit_7_naming_it():
    with ScriptedRobot() as peer:
        r = arosctl("status", "--port", peer.port, "--capture", "/dev/full")
    assert r.returncode == 7, r.stderr
    assert "arosctl: error: cannot write capture /dev/full: No space left on device" in r.stderr


def test_an_error_quotes_at_most_about_200_characters_of_what_it_rejects(tmp_path):
    script = tmp_path / "long.txt"
    script.write_text("x" * 100_000 + "\n")
    for args in (["run", str(script)], ["send", "--dry-run", "VEL", "9" * 100_000]):
        r = subprocess.run([*arosctl_exe(), *args], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2, r.stderr
        line = r.stderr.splitlines()[0]
        assert "(100,000 characters)" in line or "(100,002 characters)" in line
        assert len(line) < 400 and line.startswith("arosctl: error: ")
