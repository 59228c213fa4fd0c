"""Options declared once and shared by every subcommand (env vars `AROSCTL_*`)."""

from __future__ import annotations

from typing import Annotated

import typer

JsonOpt = Annotated[bool, typer.Option("--json", help="Machine-readable output: one JSON object per line.")]
ModelOpt = Annotated[
    str,
    typer.Option("--model", "-m", envvar="AROSCTL_MODEL", help="Robot model for unit conversion (e.g. p3dx-sh)."),
]
DebugOpt = Annotated[bool, typer.Option("--debug", help="Show tracebacks for errors.")]
