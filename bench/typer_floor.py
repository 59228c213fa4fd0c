"""Typer's own floor under a one-shot command: `python bench/typer_floor.py status ARGS…`.

The smallest Typer program that does what `arosctl status` does before its first line of work:
import Typer, declare one command with the same options (`status`'s own four and the nine
connection options, with their env vars and ranges), build the click command, and parse the
arguments. The callback does nothing and nothing of arosctl is imported. It handles the garbage
collector as `arosctl.cli.entry` does, so that the difference between `arosctl status` and this
is all arosctl's own: its imports, its decorators, the session, the wire and the output.
"""

from __future__ import annotations

import gc
import sys

gc.disable()
from typing import Annotated  # noqa: E402

import typer  # noqa: E402
import typer.main  # noqa: E402

gc.freeze()
gc.enable()

app = typer.Typer(name="arosctl", no_args_is_help=True, add_completion=True, pretty_exceptions_enable=False,
                  rich_markup_mode=None, context_settings={"help_option_names": ["-h", "--help"]})


@app.callback()
def root(version: Annotated[bool, typer.Option("--version", is_eager=True, help="Print the version.")] = False) -> None:
    """The root."""


@app.command()
def status(
    watch: Annotated[bool, typer.Option("--watch", "-w", help="Keep showing every SIP.")] = False,
    count: Annotated[int | None, typer.Option("--count", "-n", min=1, help="Stop after N SIPs.")] = None,
    laser: Annotated[bool, typer.Option("--laser", help="Start a simulator's laser.")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Machine-readable output.")] = False,
    port: Annotated[str | None, typer.Option("--port", "-p", envvar="AROSCTL_PORT", show_envvar=True,
                                             help="Serial device, HOST:PORT or sim://.")] = None,
    baud: Annotated[str | None, typer.Option("--baud", "-b", envvar="AROSCTL_BAUD", help="Baud rate.")] = None,
    model: Annotated[str | None, typer.Option("--model", "-m", envvar="AROSCTL_MODEL", help="Model.")] = None,
    timeout: Annotated[float | None, typer.Option("--timeout", envvar="AROSCTL_TIMEOUT", min=0.1,
                                                  help="Seconds.")] = None,
    capture: Annotated[str | None, typer.Option("--capture", envvar="AROSCTL_CAPTURE", help="Capture file.")] = None,
    verbose: Annotated[int, typer.Option("--verbose", "-v", count=True, help="More messages.")] = 0,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Only errors.")] = False,
    debug: Annotated[bool, typer.Option("--debug", help="Tracebacks.")] = False,
    profile: Annotated[str | None, typer.Option("--profile", envvar="AROSCTL_PROFILE", help="Profile.")] = None,
) -> None:
    """Show one decoded SIP."""


if __name__ == "__main__":
    typer.main.get_command(app).main(args=sys.argv[1:], prog_name="arosctl", standalone_mode=False)
    gc.freeze()
