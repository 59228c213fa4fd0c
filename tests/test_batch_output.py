"""A batch's stdout is data: what a `send` line sent is a message (stderr, -v only), a CSV header is
written once per table, sonar records carry the pose of their SIP, and every streaming record its
time `t`."""

from __future__ import annotations

import json
import os
import subprocess

from conftest import arosctl_exe

MIXED = """send VEL 100
sonar-poll --count 2 --csv
send VEL 0
send DHEAD 90
sonar-poll --count 1 --csv
"""
VEL_100 = "FA FB 06 0B 3B 64 00 6F 3B"
HEADER = "t,index,angle_deg,range_mm,x_mm,y_mm,th_deg"


def run(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "AROSCTL_CONFIG"}
    return subprocess.run([*arosctl_exe(), *args], input=stdin, capture_output=True, text=True, timeout=60, env=env)


def csv_rows(text: str) -> list[list[str]]:
    return [line.split(",") for line in text.splitlines()]


def check_one_table(stdout: str) -> None:
    lines = stdout.splitlines()
    assert lines[0] == HEADER and lines.count(HEADER) == 1, stdout
    assert "FA FB" not in stdout
    assert all(len(row) == 7 for row in csv_rows(stdout)), stdout


def test_a_run_scripts_stdout_is_one_csv_table_and_its_sends_are_said_only_with_v():
    quiet = run("run", "--port", "sim://", "-", stdin=MIXED)
    assert quiet.returncode == 0, quiet.stderr
    check_one_table(quiet.stdout)
    assert VEL_100 not in quiet.stderr
    verbose = run("run", "-v", "--port", "sim://", "-", stdin=MIXED)
    assert verbose.returncode == 0, verbose.stderr
    check_one_table(verbose.stdout)
    assert f"arosctl: sent {VEL_100}" in verbose.stderr


def test_a_lines_own_v_shows_what_it_sent_on_stderr():
    r = run("run", "--port", "sim://", "-", stdin="send -v VEL 100\nsend VEL 0\n")
    assert r.returncode == 0, r.stderr
    assert r.stdout == ""
    assert f"arosctl: sent {VEL_100}" in r.stderr and "0B 3B 00 00 0B 3B" not in r.stderr


def test_the_piped_shells_stdout_is_data_only_too():
    r = run("shell", "--port", "sim://", stdin=MIXED)
    assert r.returncode == 0, r.stderr
    check_one_table(r.stdout)
    v = run("shell", "-v", "--port", "sim://", stdin=MIXED)
    assert f"arosctl: sent {VEL_100}" in v.stderr and "FA FB" not in v.stdout


def test_a_header_that_differs_from_the_last_is_written_again():
    r = run("run", "--port", "sim://", "-", stdin="sonar-poll --count 1 --csv\nstatus --json\nsonar-poll --count 1 --csv\n")
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines().count(HEADER) == 1  # the same table goes on, whatever came between


def test_a_one_shot_send_still_prints_its_bytes():
    r = run("send", "--port", "sim://", "VEL", "100")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == VEL_100


def test_sonar_records_carry_the_pose_of_their_sip():
    script = "drive --enable --distance 300 --json\nsonar-poll --count 1 --json\nsonar-poll --count 1 --csv\nstatus --json\n"
    r = run("run", "--port", "sim://", "-", stdin=script)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    motion, sonar, status = json.loads(lines[0]), json.loads(lines[1]), json.loads(lines[-1])
    assert motion["type"] == "motion" and sonar["type"] == "sonar"
    # The robot stands still after the drive: every record's pose is where status says it is.
    where = status["pose"]
    assert abs(where["x_mm"] - 300) < 40
    assert (sonar["x_mm"], sonar["y_mm"], sonar["th_deg"]) == (where["x_mm"], where["y_mm"], where["th_deg"])
    rows = [row for row in csv_rows("\n".join(lines[2:-1])) if row[0] != "t"]
    assert rows and all((float(r[4]), float(r[5]), float(r[6])) == (where["x_mm"], where["y_mm"], where["th_deg"])
                        for r in rows)


def test_every_streamed_record_carries_its_time():
    watch = run("status", "--port", "sim://", "--watch", "--count", "3", "--json")
    assert watch.returncode == 0, watch.stderr
    times = [json.loads(line)["t"] for line in watch.stdout.splitlines()]
    assert len(times) == 3 and times == sorted(times) and times[0] > 1e9
    sips = run("send", "--port", "sim://", "PULSE", "--then-sips", "2", "--json")
    assert sips.returncode == 0, sips.stderr
    records = [json.loads(line) for line in sips.stdout.splitlines()]
    assert [r["type"] for r in records] == ["command", "sip", "sip"] and all(r["t"] > 1e9 for r in records[1:])
    poll = run("sonar-poll", "--port", "sim://", "--count", "2", "--json")
    assert all(json.loads(line)["t"] > 1e9 for line in poll.stdout.splitlines())


def test_a_scripts_enable_then_drive_drives(tmp_path):
    """`send ENABLE 1` then `drive`: the drive judges the motors by a SIP that shows the ENABLE,
    not by the one already on its way when the ENABLE went out (it said "motors disabled")."""
    script = tmp_path / "turn.txt"
    script.write_text("send ENABLE 1\ndrive --turn 90\n")
    r = run("run", "--port", "sim://", str(script))
    assert r.returncode == 0, r.stderr
    assert "stopped by done" in r.stdout
