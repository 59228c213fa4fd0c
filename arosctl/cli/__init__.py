"""The front ends: the `arosctl` command line (Typer) and the interactive shell (`shell`).

Layer rule: the top. May import every layer below (runtime, ui, io, links, sim, protocol); nothing
below imports it. Owns option parsing, output (data on stdout, messages on stderr through
`output.info`), exit codes (`boundary`), the batch runner and the shell; the work itself is the
library's. Each command's traits are recorded where it is defined (`main.standalone`). How a
command reaches its robot (its own session, a batch's, none while the shell is disconnected, or
only a check) is one explicit `session_handle.SessionHandle` handed to `main`, never a context
variable.
"""
