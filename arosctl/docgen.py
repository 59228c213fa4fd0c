"""Generate the shell completions and man pages from the app itself, so they never drift.

    python -m arosctl.docgen            # rewrite completions/ and man/
    python -m arosctl.docgen --check    # exit 1 if the committed files differ

Completion scripts are the app's own (they call back into `arosctl` for values: command names,
models, ports). Man pages are roff built from each command's help, options and examples.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from arosctl import __version__
from arosctl.runtime.profiles import KINDS

CONFIG_KEYS = list(KINDS)  # every key a profile may hold, in the README's order

COMPLETIONS = {"bash": "arosctl.bash", "zsh": "_arosctl", "fish": "arosctl.fish"}
DATE = "2026-12-13"  # fixed, so regenerating gives the same bytes; bump with releases

EXIT_CODES = [(0, "success"), (1, "other error"),
              (2, "usage: bad command line, argument or value — nothing was sent"),
              (3, "cannot open the port (no such device, permission, busy, refused)"),
              (4, "no sync: no robot answered the handshake"), (5, "link lost during the session"),
              (6, "robot refused: motors disabled or e-stop pressed"),
              (7, "bad file: a capture, map or config file could not be read, or the output could not be written"),
              (8, "the motion did not complete: a stall, a bumper, or a timeout before the goal (drive; its JSON "
                  "says which in stopped_by, stalled, bumpers) — the robot was stopped"),
              (130, "interrupted (Ctrl-C, SIGTERM, SIGHUP, Ctrl-Z) — the robot was given the emergency stop "
                    "(ESTOP) and the session closed; the signal's line says what the session recorded: whether "
                    "the robot reported standing still within 2 s, and whether the CLOSE went out. Ctrl-Z "
                    "(SIGTSTP) ends a one-shot command the same way and then suspends it for real; on fg "
                    "nothing moves and it exits 130 (interrupted (SIGTSTP, suspended))"),
              (141, "the reader of stdout left early (arosctl status --watch --json | head -2) — arosctl stops "
                    "quietly, as SIGPIPE ends coreutils; the robot was stopped and the session closed")]
ENVIRONMENT = [("AROSCTL_PORT", "default for --port"), ("AROSCTL_BAUD", "default for --baud"),
               ("AROSCTL_MODEL", "default for --model"), ("AROSCTL_TIMEOUT", "default for --timeout"),
               ("AROSCTL_CAPTURE", "default for --capture"), ("AROSCTL_PROFILE", "default for --profile"),
               ("AROSCTL_CONFIG", "the config file to read instead of the default"),
               ("AROSCTL_HISTORY", "the shell's history file")]


def completion_script(shell: str) -> str:
    """What the app prints for `_AROSCTL_COMPLETE=source_SHELL arosctl`."""
    env = {**os.environ, "_AROSCTL_COMPLETE": f"source_{shell}"}
    exe = Path(sys.executable).parent / "arosctl"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "arosctl"]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout
    return out if out.endswith("\n") else out + "\n"


def root_help() -> str:
    """`arosctl --help` as the full app prints it, cached for the fast lane (see cli/fast.py)."""
    env = {**os.environ, "AROSCTL_NO_FAST": "1", "COLUMNS": "100"}
    exe = Path(sys.executable).parent / "arosctl"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "arosctl"]
    return subprocess.run([*cmd, "--help"], env=env, capture_output=True, text=True, check=True).stdout


def _esc(text: str) -> str:
    out = text.replace("\\", "\\e").replace("-", "\\-")
    out = "".join(c if ord(c) < 128 else f"\\[u{ord(c):04X}]" for c in out)  # groff's Unicode escapes
    return "\n".join(("\\&" + line) if line[:1] in ".'" else line for line in out.splitlines())


def _commands() -> tuple[Any, dict[str, Any]]:
    from arosctl.cli.main import all_commands

    group = all_commands()
    return group, dict(sorted(group.commands.items()))


def _options(cmd: Any, only: set[str] | None = None, skip: set[str] | None = None) -> list[str]:
    lines = []
    ctx = cmd.make_context(cmd.name or "arosctl", [], resilient_parsing=True)
    for p in cmd.params:
        if not getattr(p, "opts", None) or p.param_type_name != "option" or getattr(p, "hidden", False):
            continue
        if (only is not None and p.name not in only) or (skip and p.name in skip):
            continue
        record = p.get_help_record(ctx)
        names = record[0] if record else ", ".join(p.opts)
        lines += [".TP", f"\\fB{_esc(names)}\\fR", _esc(p.help or "")]
        extra = []
        if getattr(p, "envvar", None):
            extra.append(f"environment: {p.envvar}")
        if p.default not in (None, False, 0, ()) and not callable(p.default):
            extra.append(f"default: {p.default}")
        if extra:
            lines[-1] += f" ({_esc('; '.join(extra))})"
    return lines


def _arg_name(p: Any) -> str:
    return str(p.metavar or p.name.upper())


def _arguments(cmd: Any) -> list[str]:
    lines = []
    for p in cmd.params:
        if p.param_type_name == "argument":
            lines += [".TP", f"\\fI{_esc(_arg_name(p))}\\fR", _esc(getattr(p, "help", "") or "")]
    return lines


def _in_help_order(commands: dict[str, Any]) -> list[tuple[str, Any]]:
    """The commands as `arosctl --help` lists them."""
    from arosctl.cli.main import COMMAND_SUMMARIES

    order = list(COMMAND_SUMMARIES)
    return sorted(commands.items(), key=lambda kv: order.index(kv[0]) if kv[0] in order else len(order))


def man_page(name: str, cmd: Any | None = None) -> str:
    group, commands = _commands()
    title = "AROSCTL" if cmd is None else f"AROSCTL-{name.upper()}"
    header = [f'.TH {title} 1 "{DATE}" "arosctl {__version__}" "User Commands"']
    if cmd is None:
        body = [".SH NAME", "arosctl \\- command-line tool, shell and simulator for Pioneer-family robots",
                ".SH SYNOPSIS", "\\fBarosctl\\fR [\\fB\\-\\-version\\fR] \\fICOMMAND\\fR [\\fIOPTIONS\\fR] "
                "[\\fIARGS\\fR...]", ".SH DESCRIPTION", _esc(group.help or ""), ".PP",
                _esc("Every command that talks to a robot takes the same connection options, and every way out of "
                     "every command (normal end, error, Ctrl-C, SIGTERM, SIGHUP, Ctrl-Z, lost link) stops the robot and "
                     "closes the session."), ".SH COMMANDS"]
        for sub, c in commands.items():
            body += [".TP", f"\\fBarosctl\\-{_esc(sub)}\\fR(1)", _esc((c.help or "").splitlines()[0])]
        from arosctl.cli.options import _CONNECTION_PARAMS, takes_connection

        sharing = [sub for sub, c in _in_help_order(commands) if takes_connection(c.callback)]
        body += [".SH CONNECTION OPTIONS",
                 _esc(f"Shared by {', '.join(sharing[:-1])} and {sharing[-1]}:")]

        body += _options(commands["sync"], only=set(_CONNECTION_PARAMS))
        body += [".SH EXIT STATUS"]
        for code, meaning in EXIT_CODES:
            body += [".TP", f"\\fB{code}\\fR", _esc(meaning)]
        body += [".SH ENVIRONMENT"]
        for var, meaning in ENVIRONMENT:
            body += [".TP", f"\\fB{var}\\fR", _esc(meaning)]
        body += [".SH FILES", ".TP", "\\fI~/.config/arosctl/config.toml\\fR",
                 _esc("optional configuration: [defaults] and [profiles.NAME] tables with "
                      f"{', '.join(CONFIG_KEYS)} (max_vel, max_rvel: the shell's teleop limits, mm/s and deg/s; "
                      "precedence: command line > environment > profile > defaults); AROSCTL_CONFIG names "
                      "another file, which must exist"),
                 ".TP", "\\fI~/.local/state/arosctl/history\\fR", _esc("the shell's command history"),
                 ".TP", "\\fI*.aroslog\\fR, \\fI*.aroslog.gz\\fR",
                 _esc("captures: one line per packet, '(EPOCH.MICROS) tx|rx|rx-junk|rx-bad HEX'")]
        body += [".SH EXAMPLES", ".nf",
                 _esc("arosctl drive --port sim:// --enable --distance 1000\n"
                      "arosctl sync --port /dev/ttyUSB0\n"
                      "arosctl status --port localhost:8101 --json\n"
                      "arosctl shell --port sim://\n"
                      "arosctl sniff --listen 127.0.0.1:8102 --port localhost:8101"), ".fi",
                 ".SH SEE ALSO", ", ".join(f"\\fBarosctl\\-{_esc(s)}\\fR(1)" for s in commands)]
    else:
        help_text = cmd.help or ""
        body = [".SH NAME", f"arosctl\\-{_esc(name)} \\- {_esc(help_text.splitlines()[0] if help_text else name)}",
                ".SH SYNOPSIS", f"\\fBarosctl {_esc(name)}\\fR [\\fIOPTIONS\\fR]"
                + "".join(f" \\fI{_esc(_arg_name(p))}\\fR" for p in cmd.params
                          if p.param_type_name == "argument"),
                ".SH DESCRIPTION", _esc(help_text)]
        args = _arguments(cmd)
        if args:
            body += [".SH ARGUMENTS", *args]
        from arosctl.cli.options import _CONNECTION_PARAMS, takes_connection

        shared = takes_connection(cmd.callback)  # sim's --model or plot's -q are their own options
        own = _options(cmd, skip=set(_CONNECTION_PARAMS) if shared else None)
        body += [".SH OPTIONS", *own]
        if shared:
            body += [".PP", _esc("And the connection options (--port, --baud, --model, --timeout, --capture, "
                                 "--profile, -v, -q, --debug): see arosctl(1).")]
        if name == "shell":
            body += shell_sections()
        from arosctl.cli.main import examples_of

        if examples_of(cmd):
            body += [".SH EXAMPLES", ".nf", _esc("\n".join(examples_of(cmd))), ".fi"]
        body += [".SH SEE ALSO", "\\fBarosctl\\fR(1)"]
    return "\n".join(header + body) + "\n"


def shell_sections() -> list[str]:
    """The shell's own words, its prompt's keys and teleop's keys, from the tables `help` and `?`
    are made from (`cli/shell_words.py`, `ui/keys.py`)."""
    from arosctl.cli.shell_words import PROMPT_KEYS, SHELL_WORD_HELP, usage_of
    from arosctl.ui.keys import ARROW_LAYOUT, ROS_LAYOUT, STEP_RVEL_DEG_S, STEP_VEL_MM_S, described

    lines = [".SH SHELL COMMANDS", _esc("Besides every arosctl command, with the same syntax:")]
    for word, text in SHELL_WORD_HELP.items():
        lines += [".TP", f"\\fB{_esc(usage_of(word))}\\fR", _esc(text.split(": ", 1)[1])]
    lines += [".PP", _esc(f"At the prompt: {PROMPT_KEYS}.")]
    lines += [".SH TELEOP KEYS", _esc(f"Each press of an arrow changes the speed by {STEP_VEL_MM_S} mm/s or the turn "
                                      f"rate by {STEP_RVEL_DEG_S}°/s; ? lists these keys on the screen.")]
    for title, layout in (("The arrow layout (the default):", ARROW_LAYOUT),
                          ("The ROS layout (--ros, or L):", ROS_LAYOUT)):
        lines += [".PP", _esc(title)]
        for key in layout:
            lines += [".TP", f"\\fB{_esc(key.keys)}\\fR", _esc(described(key))]
    return lines


def expected_files(root: Path) -> dict[Path, str]:
    """Every generated file under the source tree `root`, with the text it should have."""
    files: dict[Path, str] = {}
    for shell, filename in COMPLETIONS.items():
        files[root / "completions" / filename] = completion_script(shell)
    _, commands = _commands()
    files[root / "man" / "arosctl.1"] = man_page("arosctl")
    files[root / "arosctl" / "cli" / "help.txt"] = root_help()
    for name, cmd in commands.items():
        files[root / "man" / f"arosctl-{name}.1"] = man_page(name, cmd)
    return files


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m arosctl.docgen")
    ap.add_argument("--check", action="store_true", help="only compare; exit 1 on any difference")
    ap.add_argument("--root", type=Path, default=Path.cwd(), help="the source tree (default: here)")
    args = ap.parse_args(argv)
    os.environ.setdefault("COLUMNS", "100")
    stale = []
    root: Path = args.root
    for path, text in expected_files(root).items():
        if not path.exists() or path.read_text() != text:
            stale.append(path)
            if not args.check:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(text)
    for path in stale:
        print(f"{'stale' if args.check else 'wrote'}: {path.relative_to(root)}")
    return 1 if (args.check and stale) else 0


if __name__ == "__main__":
    sys.exit(main())
