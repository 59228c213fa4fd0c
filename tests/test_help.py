"""Help that reads well: bare `arosctl`, the command list's order and whole summaries, examples one
per line, named metavars, env vars named only when they gave the value, sensible suggestions, the
man page's FILES, and a tone given the wrong way round."""

from __future__ import annotations

import os
import re
import subprocess

import pytest

from conftest import ROOT, arosctl_exe

ORDER = ["sync", "status", "config", "drive", "send", "sonar-poll", "say", "sniff", "decode", "replay", "plot",
         "run", "shell", "sim", "serve", "ports"]


def run(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    full = {**os.environ, "COLUMNS": "100", **(env or {})}
    full.pop("AROSCTL_CONFIG", None)
    return subprocess.run([*arosctl_exe(), *args], capture_output=True, text=True, timeout=60, env=full)


def listed_commands(text: str) -> list[tuple[str, str]]:
    section = text.split("Commands:\n", 1)[1]
    return [(m.group(1), m.group(2)) for m in re.finditer(r"^  (\S+)\s+(.*)$", section, flags=re.M)]


@pytest.mark.parametrize("fast", [True, False], ids=["fast lane", "full app"])
def test_bare_arosctl_prints_the_usage_and_the_commands(fast):
    r = run(env={} if fast else {"AROSCTL_NO_FAST": "1"})
    assert r.returncode == 0 and r.stderr == ""
    assert r.stdout.startswith("Usage: arosctl") and "Commands:" in r.stdout
    assert r.stdout == run("--help").stdout


def test_commands_are_listed_in_order_with_whole_summaries():
    listed = listed_commands(run("--help", env={"AROSCTL_NO_FAST": "1"}).stdout)
    assert [name for name, _ in listed] == ORDER
    for name, summary in listed:
        assert summary.endswith(".") and not summary.endswith("..."), (name, summary)


@pytest.mark.parametrize("name", ORDER)
def test_help_shows_examples_one_per_line_and_named_metavars(name):
    text = run(name, "--help").stdout
    assert "   |   " not in text
    if "Example" in text:
        examples = text.split("Example", 1)[1].splitlines()[1:]
        assert [line for line in examples if line.strip()], name
        for line in examples:
            if line.strip():
                assert line.startswith("    "), (name, line)  # each on its own line, as written
    options = text.split("Options:", 1)[1].split("Example", 1)[0]
    assert not re.search(r"-\w+ <|RANGE", options), options


def test_the_options_metavars_say_what_they_take():
    drive = run("drive", "--help").stdout
    for words in ("--vel MM_S", "--rvel DEG_S", "--for SECONDS", "--timeout SECONDS", "--capture FILE",
                  "--port PORT"):
        assert words in drive, words
    assert "--input FILE" in run("sniff", "--help").stdout


def test_an_env_var_is_named_only_when_the_bad_value_came_from_it():
    given = run("status", "--port", "sim://", "--timeout", "0")
    assert given.returncode == 2
    assert "Invalid value for '--timeout': 0.0" in given.stderr and "env var" not in given.stderr
    from_env = run("status", "--port", "sim://", env={"AROSCTL_TIMEOUT": "0"})
    assert from_env.returncode == 2 and "(env var: 'AROSCTL_TIMEOUT')" in from_env.stderr


def test_suggestions_only_when_they_look_like_what_was_typed():
    bogus = run("status", "--bogus")
    assert bogus.returncode == 2
    assert "No such option: --bogus" in bogus.stderr and "--baud" not in bogus.stderr
    assert "--verbose" not in bogus.stderr
    typo = run("status", "--jsno")
    assert "did you mean --json?" in typo.stderr


def test_the_man_page_lists_every_profile_key_the_readme_shows():
    readme = (ROOT / "README.md").read_text()
    toml = readme.split("```toml\n", 1)[1].split("```", 1)[0]
    keys = set(re.findall(r"^(\w+) = ", toml, flags=re.M))
    assert {"max_vel", "max_rvel", "port", "baud", "model"} <= keys
    files = (ROOT / "man" / "arosctl.1").read_text().split(".SH FILES", 1)[1].split(".SH ", 1)[0]
    for key in keys:
        assert key.replace("_", "_") in files, key
    from arosctl.runtime.profiles import KEYS

    assert all(k in files for k in KEYS)


def test_a_tone_given_duration_first_with_a_note_says_so():
    r = run("say", "--dry-run", "200:C5")
    assert r.returncode == 2
    assert "a note name goes first (C5:200)" in r.stderr and "Traceback" not in r.stderr
