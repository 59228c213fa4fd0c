"""The console-script entry point: the fast lane first, the full Typer app otherwise.

One process runs one command, so the garbage collector is told what start-up is: the imports
(Typer and the app, some 40 ms) make tens of thousands of objects that live until the exit and
almost no garbage, so no collection runs while they load, and what they made is then frozen
(never scanned again). Collection is back on before the command runs, and on the way out the
objects still alive are frozen too: every port and file was closed by its `with` block before
here, and the interpreter's collections at shutdown would only scan them all to find nothing
to free. Together these save a one-shot command about a fifth of its time.
"""

from __future__ import annotations

import gc
import sys


def run() -> None:
    gc.disable()
    if sys.stdout is None:  # started with stdout closed (`>&-`): writing the output fails, and says so
        from arosctl.cli.output import ClosedStdout

        sys.stdout = ClosedStdout()
    from arosctl.cli.fast import try_fast

    argv = sys.argv[1:]
    code = try_fast(argv)
    if code is None:
        from arosctl.cli.main import main

        gc.freeze()
        gc.enable()
        code = main(argv)
    else:
        gc.enable()
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        from arosctl.cli.boundary import stdout_closed

        code = code or stdout_closed()
    except OSError as exc:  # what was still buffered would not go (a full disk): said once, exit 7
        from arosctl.cli.boundary import output_failed

        code = output_failed(exc, code)
    gc.freeze()
    sys.exit(code)
