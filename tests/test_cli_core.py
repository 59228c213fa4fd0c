"""The first CLI slice in a subprocess: --version, send --dry-run, decode, exit codes."""

from __future__ import annotations

import json
import subprocess

import pytest

from conftest import arosctl_exe, load_vectors

SIPS = load_vectors("sips.json")


def run(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*arosctl_exe(), *args], input=stdin, capture_output=True, text=True, timeout=60)


def test_version():
    r = run("--version")
    assert r.returncode == 0 and r.stdout.startswith("arosctl ")


def test_send_dry_run_prints_the_exact_packet():
    r = run("send", "--dry-run", "VEL", "-200")
    assert r.returncode == 0
    assert "".join(r.stdout.split()).upper() == "FAFB060B1BC800D31B"


def test_send_dry_run_json_names_the_command():
    r = run("send", "--dry-run", "--json", "vel2", "10", "-10")
    obj = json.loads(r.stdout)
    assert obj == {"type": "command", "name": "VEL2", "number": 32, "arg": [10, -10], "hex": "FA FB 06 20 3B F6 0A 16 45"}


@pytest.mark.parametrize("args", [["VEL", "-32768"], ["VEL", "abc"], ["NOSUCH"], ["ENABLE", "2"], ["SETO", "1"]])
def test_bad_send_arguments_exit_2_with_one_line_and_no_stdout(args):
    r = run("send", "--dry-run", *args)
    assert r.returncode == 2
    assert r.stdout == ""
    assert r.stderr.startswith("arosctl: error: ")
    assert "Traceback" not in r.stderr


def test_decode_json_of_the_first_sip_vector_prints_its_converted_values():
    v = SIPS["motor_sips"][0]
    r = run("decode", "--json", v["hex"])
    assert r.returncode == 0
    obj = json.loads(r.stdout)
    want = dict(v["converted"])
    want["th_deg"] = want.pop("th_deg_exact")
    for k, w in want.items():
        assert obj[k] == pytest.approx(w, abs=1e-3) if isinstance(w, float) else obj[k] == w
    assert obj["type"] == "sip" and obj["raw"]["x_raw"] == 1000


def test_decode_reads_stdin_and_prints_one_object_per_packet():
    hexes = "\n".join(v["hex"] for v in SIPS["other_sips"][:3])
    r = run("decode", "--json", "-", stdin=hexes)
    lines = r.stdout.splitlines()
    assert [json.loads(x)["type"] for x in lines] == ["sync0", "sync1", "sync2"]


def test_decode_model_changes_the_conversion():
    v = SIPS["motor_sips"][1]
    r = run("decode", "--json", "--model", "p2dx", v["hex"])
    assert json.loads(r.stdout)["x_mm"] == pytest.approx(27511.68)


@pytest.mark.parametrize("bad", ["FA FB 0", "zz", "FA FB 03 00 00 01"])
def test_decode_bad_input_exits_2(bad):
    r = run("decode", bad)
    assert r.returncode == 2 and r.stdout == ""


def test_decode_tx_names_commands():
    r = run("decode", "--dir", "tx", "--json", "FA FB 06 0B 1B C8 00 D3 1B")
    assert json.loads(r.stdout) == {"type": "command", "name": "VEL", "number": 11, "arg": -200}
