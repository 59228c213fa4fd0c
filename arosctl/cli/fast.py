"""The fast lane: the hottest one-shot forms, answered without importing Typer.

Scripts call `arosctl send --dry-run …` and `arosctl decode …` in tight loops, and Typer (with
the click it carries) costs several times Python's own start-up. Only exact, simple forms are
taken here — `--help`/`--version` at the top level, `send` with `--dry-run`/`-n`, `--json`,
`--aria-string`, and `decode` with `--json`, `--model`, `--dir` and hex words. Anything else
(any other option, stdin, a narrow terminal) returns None and goes through the full app. The
work itself is the same code the Typer commands call (`sending`, `decoding`, `boundary`), and a
test checks that both lanes print the same bytes and exit codes. `AROSCTL_NO_FAST=1` turns the
lane off.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence

MIN_HELP_WIDTH = 80  # Typer/click wrap help at min(terminal, 80) − 2, so one cached text fits all wide terminals


def _number(word: str) -> bool:
    """Is `word` a (negative) number rather than an option?"""
    try:
        int(word.replace("_", ""), 0)
        return True
    except ValueError:
        pass
    try:
        float(word)
        return True
    except ValueError:
        return False


def _guarded(action: Callable[[], None], debug: bool = False) -> int:
    from arosctl.errors import ArosError

    try:
        action()
    except ArosError as exc:
        from arosctl.cli.boundary import report

        return report(exc, debug=debug)
    except BrokenPipeError:
        from arosctl.cli.boundary import stdout_closed

        return stdout_closed()
    return 0


def _write(text: str) -> int:
    """Text that is all of the output (the version, the help), as `_guarded` handles what it cannot write."""
    try:
        sys.stdout.write(text)
    except BrokenPipeError:
        from arosctl.cli.boundary import stdout_closed

        return stdout_closed()
    except OSError as exc:
        from arosctl.cli.boundary import output_failed

        return output_failed(exc, 0)
    return 0


def _send(args: Sequence[str]) -> int | None:
    dry = json_out = aria = False
    words: list[str] = []
    for i, word in enumerate(args):
        if word in ("--dry-run", "-n"):
            dry = True
        elif word == "--json":
            json_out = True
        elif word == "--aria-string":
            aria = True
        elif word == "--":
            words += list(args[i + 1 :])
            break
        elif word.startswith("-") and not _number(word):
            return None
        else:
            words.append(word)
    if not dry or not words:
        return None

    def act() -> None:
        from arosctl.cli.sending import build_packet, print_sent
        from arosctl.protocol.command_view import describe_command
        from arosctl.protocol.packet import Packet

        packet = build_packet(words[0], words[1:], raw_hex=None, fix_checksum=False, aria_string=aria)
        print_sent(describe_command(Packet(packet), handshake=words[0].upper().startswith("SYNC")), packet, json_out)

    return _guarded(act)


def _decode(args: Sequence[str]) -> int | None:
    json_out = False
    from arosctl.protocol.models import DEFAULT_MODEL

    model = os.environ.get("AROSCTL_MODEL") or DEFAULT_MODEL
    direction = "rx"
    words: list[str] = []
    it = iter(args)
    for word in it:
        if word == "--json":
            json_out = True
        elif word in ("--model", "-m", "--dir"):
            value = next(it, None)
            if value is None:
                return None
            if word == "--dir":
                direction = value
            else:
                model = value
        elif word.startswith("--model="):
            model = word.split("=", 1)[1]
        elif word.startswith("--dir="):
            direction = word.split("=", 1)[1]
        elif word.startswith("-"):
            return None  # stdin (-) and every other option: the full app
        else:
            words.append(word)
    if not words:
        return None

    def act() -> None:
        from arosctl.cli.decoding import decode_words

        decode_words(words, model, json_out, direction)

    return _guarded(act)


def cached_help() -> str | None:
    """help.txt beside this module (written by `python -m arosctl.docgen`, drift-tested)."""
    try:
        with open(os.path.join(os.path.dirname(__file__), "help.txt"), encoding="utf-8") as f:
            return f.read()
    except OSError:
        return None


def terminal_columns() -> int:
    """As shutil.get_terminal_size() decides it (COLUMNS, then the terminal, then 80), without shutil."""
    try:
        return int(os.environ["COLUMNS"])
    except (KeyError, ValueError):
        pass
    try:
        return os.get_terminal_size(sys.__stdout__.fileno()).columns  # type: ignore[union-attr]
    except (AttributeError, ValueError, OSError):
        return 80


def try_fast(argv: Sequence[str]) -> int | None:
    """The exit status if the fast lane handled `argv`, else None."""
    if os.environ.get("AROSCTL_NO_FAST"):
        return None
    if not argv and any(k.endswith("_COMPLETE") for k in os.environ):
        return None  # the shell asking for completions
    head, rest = (argv[0], argv[1:]) if argv else ("--help", [])  # bare `arosctl` is `arosctl --help`
    if head == "--version" and not rest:
        from arosctl import __version__

        return _write(f"arosctl {__version__}\n")
    if head in ("--help", "-h") and not rest:
        text = cached_help()
        if text is None or terminal_columns() < MIN_HELP_WIDTH:
            return None
        return _write(text)
    if head == "send":
        return _send(rest)
    if head == "decode":
        return _decode(rest)
    return None
