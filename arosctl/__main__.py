"""`python -m arosctl` runs the command-line tool."""

from arosctl.cli.entry import run

run()
