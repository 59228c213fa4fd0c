"""Completions and man pages match the app (drift), man pages render, and the README's examples run."""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys

import pytest

from arosctl.docgen import expected_files
from conftest import ROOT, arosctl_exe

README = (ROOT / "README.md").read_text()


def test_completions_and_man_pages_are_up_to_date():
    os.environ.setdefault("COLUMNS", "100")
    stale = [str(p.relative_to(ROOT)) for p, text in expected_files(ROOT).items()
             if not p.exists() or p.read_text() != text]
    assert not stale, f"regenerate with `python -m arosctl.docgen`: {stale}"


@pytest.mark.skipif(shutil.which("groff") is None, reason="groff is not installed here")
def test_man_pages_render_cleanly_with_groff():
    pages = sorted((ROOT / "man").glob("*.1"))
    assert len(pages) >= 15
    for page in pages:
        r = subprocess.run(["groff", "-man", "-Tutf8", "-ww", "-z", str(page)], capture_output=True, text=True)
        assert r.returncode == 0 and r.stderr == "", (page.name, r.stderr)


def _help_options(command: str) -> set[str]:
    """The option names `arosctl COMMAND --help` lists (without -h/--help)."""
    env = {**os.environ, "COLUMNS": "100"}
    r = subprocess.run([*arosctl_exe(), command, "--help"], env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    section = r.stdout.split("\nOptions:\n", 1)[1].split("\n\n", 1)[0]
    names = set()
    for line in section.splitlines():
        if re.match(r"  -", line):
            names.update(re.findall(r"(?<![\w-])--?[A-Za-z][\w-]*", re.split(r"\s{2,}", line.strip())[0]))
    return names - {"-h", "--help"}


def _man_options(page: str, section: str = "OPTIONS") -> set[str]:
    """The option names a man page's section lists in its .TP entries."""
    text = page.split(f"\n.SH {section}\n", 1)[1].split("\n.SH ", 1)[0]
    names = set()
    for head in re.findall(r"^\.TP\n\\fB(.*?)\\fR", text, flags=re.M):
        names.update(re.findall(r"(?<![\w-])--?[A-Za-z][\w-]*", head.replace("\\-", "-")))
    return names


CONNECTION_SENTENCE = "And the connection options"


def test_every_man_page_lists_exactly_the_options_of_its_command():
    connection = _man_options((ROOT / "man" / "arosctl.1").read_text(), "CONNECTION OPTIONS")
    assert {"--port", "-p", "--model", "-m", "--quiet", "-q", "--profile"} <= connection
    pages = sorted((ROOT / "man").glob("arosctl-*.1"))
    assert len(pages) >= 15
    for path in pages:
        command = path.name.removeprefix("arosctl-").removesuffix(".1")
        page = path.read_text()
        listed = _man_options(page)
        shared = CONNECTION_SENTENCE in page
        if shared:
            assert not listed & connection, (command, listed & connection)  # said once, in arosctl(1)
            listed |= connection
        assert listed == _help_options(command), (command, listed ^ _help_options(command))


def test_the_connection_options_are_named_only_where_a_command_takes_them():
    for command in ("sim", "decode", "plot"):
        page = (ROOT / "man" / f"arosctl-{command}.1").read_text()
        assert CONNECTION_SENTENCE not in page, command
        assert "--port" not in _help_options(command), command
    for command in ("sync", "drive", "sniff", "run"):
        assert CONNECTION_SENTENCE in (ROOT / "man" / f"arosctl-{command}.1").read_text(), command


def test_dynamic_completion_of_values():
    def complete(words: str, cword: int) -> list[str]:
        env = {**os.environ, "COMP_WORDS": words, "COMP_CWORD": str(cword), "_AROSCTL_COMPLETE": "complete_bash"}
        return subprocess.run(arosctl_exe(), env=env, capture_output=True, text=True, timeout=30).stdout.split()

    assert {"VEL", "VEL2"} <= set(complete("arosctl send VE", 2))
    assert "p3at-sh" in complete("arosctl sim --model p3", 3)
    assert "sim://" in complete("arosctl sync --port ", 3)
    assert complete("arosctl sonar", 1) == ["sonar-poll"]


def python_api_example() -> str:
    """The ```python block of the README's "Python API" section."""
    section = README.split("## Python API", 1)[1].split("\n## ", 1)[0]
    (block,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    return block


def test_the_readme_python_api_example_runs_against_sim(tmp_path):
    script = tmp_path / "example.py"
    script.write_text(python_api_example())
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "connected to arosctl-sim p3dx-sh" in r.stdout
    assert "drove 1000 mm, stopped by done" in r.stdout
    assert r.stdout.count("battery") == 3 and "sonar: {0:" in r.stdout


def readme_blocks() -> list[str]:
    """The ```console blocks outside the quickstart (that one is run by .ci/run, verbatim)."""
    text = re.sub(r"<!-- quickstart -->.*?<!-- /quickstart -->", "", README, flags=re.S)
    return re.findall(r"```console\n(.*?)```", text, flags=re.S)


def test_the_readme_has_a_run_example_for_every_command():
    examples = "\n".join(readme_blocks())  # only the blocks that test_readme_example_runs runs
    for name in ("sync", "status", "config", "drive", "send", "sonar-poll", "say", "sniff", "decode", "replay",
                 "run", "shell", "sim", "serve", "ports", "plot"):
        assert f"arosctl {name}" in examples, name


def showing_something(command: str) -> str:
    """A command line that pipes into jq, made to fail unless every stage succeeds and jq shows
    something: an example that prints nothing, `{}`, `[]` or `null` shows nothing of what it is for."""
    if "| jq" not in command:
        return command
    return (f"out=$(set -o pipefail; {command}); printf '%s\\n' \"$out\"\n"
            f"grep -qvxE '[[:space:]]*(null|\\{{\\}}|\\[\\]|\"\")?[[:space:]]*' <<<\"$out\" || "
            f"{{ echo {shlex.quote('shows nothing: ' + command)} >&2; exit 99; }}")


@pytest.mark.xdist_group("localhost-8101")  # the usual port: one test at a time uses it
@pytest.mark.parametrize("block", readme_blocks(), ids=lambda b: b.strip().splitlines()[0][2:50])
def test_readme_example_runs(block, tmp_path):
    if "jq" in block and shutil.which("jq") is None:
        pytest.skip("jq is not installed here")
    commands = [line[2:] for line in block.splitlines() if line.startswith("$ ")]
    script = ("set -e\ntrap 'rc=$?; jobs -p | xargs -r kill 2>/dev/null; wait; exit $rc' EXIT\n"
              + "\n".join(map(showing_something, commands)) + "\n")
    env = {**os.environ, "PATH": f"{os.path.dirname(arosctl_exe()[0])}:{os.environ['PATH']}",
           "AROSCTL_HISTORY": str(tmp_path / "history")}
    if arosctl_exe()[0] == sys.executable:
        pytest.skip("arosctl is not installed as a command")
    r = subprocess.run(["bash", "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, f"{block}\n--- stdout\n{r.stdout[-2000:]}\n--- stderr\n{r.stderr[-2000:]}"
