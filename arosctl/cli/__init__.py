"""The `arosctl` command-line tool (Typer): thin commands over the library, one error boundary."""
