"""The console-script entry point: the fast lane first, the full Typer app otherwise."""

from __future__ import annotations

import sys


def run() -> None:
    from arosctl.cli.fast import try_fast

    argv = sys.argv[1:]
    code = try_fast(argv)
    if code is None:
        from arosctl.cli.main import main

        code = main(argv)
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        from arosctl.cli.boundary import stdout_closed

        code = code or stdout_closed()
    sys.exit(code)
