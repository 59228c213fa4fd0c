"""`python -m arosctl` runs the command-line tool."""

from arosctl.cli.main import run

run()
