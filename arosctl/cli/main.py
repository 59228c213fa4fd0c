"""The `arosctl` application: the Typer app, its subcommands, and the error boundary around them.

Subcommand modules are imported here only to register themselves; each keeps its heavy imports
(pyserial, prompt-toolkit, the simulator) inside the function that needs them, so that
`arosctl --help` and one-shot commands start quickly.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

import typer

from arosctl import __version__
from arosctl.cli.exitcodes import ExitStatus
from arosctl.cli.output import info

if TYPE_CHECKING:
    from arosctl.cli.session_handle import SessionHandle

app = typer.Typer(
    name="arosctl",
    help="Talk to Pioneer-family robots (AROS / P2OS / ARCOS) and their simulators.\n\n"
    "Connect with --port: a serial device, HOST:PORT, a pyserial URL, or sim:// for the built-in "
    "simulator.",
    no_args_is_help=True,
    add_completion=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        from arosctl.cli.output import emit_line

        emit_line(f"arosctl {__version__}")
        raise typer.Exit()


@app.callback()
def root(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit.")
    ] = False,
) -> None:
    """Talk to Pioneer-family robots (AROS / P2OS / ARCOS) and their simulators."""


# Each module adds its commands to `app` when imported. Typer builds every parameter of every
# registered command on each invocation (inspecting signatures, some milliseconds apiece), so a
# run registers only the command it was asked for; --help, completion and errors load them all.
COMMAND_MODULES = {
    "sync": "cmd_sync", "status": "cmd_status", "config": "cmd_status", "ports": "cmd_status",
    "drive": "cmd_drive", "send": "cmd_send", "sonar-poll": "cmd_sonar", "say": "cmd_say", "sniff": "cmd_sniff",
    "decode": "cmd_decode", "replay": "cmd_replay", "run": "cmd_run", "shell": "cmd_shell", "sim": "cmd_sim",
    "plot": "cmd_plot", "serve": "cmd_serve",
}
_built: dict[int, Any] = {}

# How `arosctl --help` lists the commands: connect and look, move, sensors, sound, traffic, files,
# batches and the shell, the simulator, ports; each with a summary that fits the listing whole
# (click would cut a longer first sentence off at "..."). A command missing here comes last.
COMMAND_SUMMARIES = {
    "sync": "Connect, identify the robot, read its CONFIG, and disconnect.",
    "status": "Show one decoded SIP, or watch them (--watch).",
    "config": "Show the robot's CONFIG packet: limits, SIP cycle, firmware.",
    "drive": "Drive, wait until done, stop, and print the final pose.",
    "send": "Send one command (by name or number) and print what was sent.",
    "sonar-poll": "Sonar readings: a live table, lines, CSV or JSON.",
    "say": "Play tones, notes or a built-in tune on the buzzer.",
    "sniff": "Decode traffic both ways: as a proxy, from a file, or on a tap.",
    "decode": "Decode packets given as hex and print each one.",
    "replay": "Play a capture back, to a robot or to a client.",
    "plot": "Draw a capture's path and sonar returns to an image.",
    "run": "Run a script of commands over one session.",
    "shell": "An interactive shell with a live dashboard and teleop.",
    "sim": "Simulate robots that behave like the real firmware.",
    "serve": "Share one robot with many programs: one session, many clients.",
    "ports": "List serial ports (USB adapters with VID:PID).",
}

# One name per option, whichever command it is on (click would show `<float range>`), unless
# a command gives the option another meaning.
METAVARS = {
    "--vel": "MM_S", "--rvel": "DEG_S", "--max-vel": "MM_S", "--max-rvel": "DEG_S", "--for": "SECONDS",
    "--distance": "MM", "--turn": "DEG", "--heading": "DEG", "--timeout": "SECONDS", "--duration": "SECONDS",
    "--deadman": "SECONDS", "--port": "PORT", "--to": "PORT", "--rx": "PORT", "--tx": "PORT", "--baud": "BAUD",
    "--model": "MODEL", "--capture": "FILE", "--input": "FILE", "--map": "FILE", "--output": "FILE",
    "--profile": "NAME", "--name": "NAME", "--tune": "NAME", "--count": "N", "--robots": "N", "--seed": "N",
    "--listen": "HOST:PORT", "--serve": "HOST:PORT", "--format": "FORMAT", "--type": "NAMES", "--dir": "tx|rx",
    "--speed": "FACTOR", "--allow": "CIDR", "--cmd": "COMMANDS", "--link": "PATH", "--start": "X,Y,TH", "--sequence": "LIST",
    "--hex": "HEX", "--title": "TEXT", "--then-sips": "N", "--width": "PIXELS", "--height": "PIXELS",
    "--from": "SECONDS", "plot --to": "SECONDS",  # `COMMAND --option`: where a command means something else
}
_BY_TYPE = {"integer": "N", "float": "NUMBER", "text": "TEXT"}


def example_lines(epilog: str | None) -> list[str]:
    """The examples of an epilog written as 'Examples: a   |   b', one each."""
    if not epilog:
        return []
    text = epilog.split(":", 1)[1] if epilog.startswith(("Examples:", "Example:")) else epilog
    return [e.strip() for e in text.split("   |   ") if e.strip()]


def examples_of(cmd: Any) -> list[str]:
    """A command's examples, one each (as `_dress` laid them out)."""
    epilog = cmd.epilog or ""
    return [e.strip() for e in epilog.split("\b\n", 1)[1].splitlines()] if "\b\n" in epilog else []


def _dress(group: Any) -> None:
    """The listing order and summaries, examples one per line, and named metavars."""
    order = [*COMMAND_SUMMARIES, *(n for n in group.commands if n not in COMMAND_SUMMARIES)]
    group.commands = {n: group.commands[n] for n in order if n in group.commands}
    for name, cmd in group.commands.items():
        cmd.short_help = COMMAND_SUMMARIES.get(name, cmd.short_help)
        examples = example_lines(cmd.epilog)
        if examples:  # \b: click keeps the lines of this paragraph as they are
            cmd.epilog = ("Examples:" if len(examples) > 1 else "Example:") + "\n\n\b\n" + "\n".join(
                f"  {e}" for e in examples)
        for p in cmd.params:
            if p.param_type_name != "option" or p.is_flag or p.count or p.metavar:
                continue
            long = next((o for o in p.opts if o.startswith("--")), "")
            kind = p.type.name.split()[0]  # "float range" is a float
            p.metavar = METAVARS.get(f"{name} {long}") or METAVARS.get(long) or _BY_TYPE.get(kind, kind.upper())
F = TypeVar("F", bound=Callable[..., Any])


def standalone(command: F) -> F:
    """Mark a command that is itself a session loop or a server (`run`, `shell`, `sim`): it is not
    one line of a batch or the shell. Put it above `@app.command(...)`."""
    command.in_batch = False  # type: ignore[attr-defined]
    return command


def runs_in_batch(name: str) -> bool:
    """Whether `name` can be one line of `run`, piped input or the shell (unknown names: Typer says)."""
    if name not in COMMAND_MODULES:
        return True
    load_commands([name])
    for registered in app.registered_commands:
        callback = registered.callback
        if callback is not None and (registered.name or callback.__name__.replace("_", "-")) == name:
            return bool(getattr(callback, "in_batch", True))
    return True


def load_commands(names: Sequence[str] | None = None) -> None:
    """Register the commands `names` (all of them when None)."""
    import importlib

    for module in sorted({COMMAND_MODULES[n] for n in (names or COMMAND_MODULES)}):
        importlib.import_module(f"arosctl.cli.{module}")


def all_commands() -> Any:
    """The click command group with every command registered (docs, completion, the shell)."""
    load_commands()
    return _click_app()


def _click_app() -> Any:
    key = len(app.registered_commands)
    if key not in _built:
        _built[key] = typer.main.get_command(app)
        _dress(_built[key])
    return _built[key]


def _completing() -> bool:
    """Is this the shell asking for completions (it runs `arosctl` with _AROSCTL_COMPLETE set)?"""
    import os

    return any(k.endswith("_COMPLETE") for k in os.environ)


def _register_for(args: Sequence[str]) -> None:
    wanted = args[0] if args else None
    import os

    if wanted in COMMAND_MODULES and not any(k.endswith("_COMPLETE") for k in os.environ):
        load_commands([wanted])
    else:
        load_commands()


class ScriptChecked(BaseException):
    """Raised where a checked command would open its session (see `checking_only`): everything
    before that point — options, values, the motion asked for — was accepted."""


def _usage_message(exc: Any) -> str:
    """Click's message, with only suggestions that look like what was typed (click's own
    cut-off offers --baud and --verbose for --bogus), and an option's env var named only when
    the bad value came from it."""
    param, ctx = getattr(exc, "param", None), getattr(exc, "ctx", None)
    if param is not None and ctx is not None and getattr(exc, "param_hint", None) is None and param.opts:
        from typer._click.core import ParameterSource

        if ctx.get_parameter_source(param.name) is not ParameterSource.ENVIRONMENT:
            exc.param_hint = " / ".join(f"'{o}'" for o in param.opts)
    name, possible = getattr(exc, "option_name", None), getattr(exc, "possibilities", None)
    if name and possible is not None:
        import difflib

        close = difflib.get_close_matches(name, possible, n=3, cutoff=0.75)
        return str(exc.message) + (f" (did you mean {' or '.join(sorted(close))}?)" if close else "")
    return str(exc.format_message())


def _parse(group: Any, args: list[str]) -> None:
    """Parse a command line as running it would (options, types, ranges), and run nothing."""
    ctx = group.make_context("arosctl", [], resilient_parsing=True)
    sub = group.get_command(ctx, args[0]) if args and not args[0].startswith("-") else None
    if sub is None:  # no such command (or top-level options): the real run says so, and runs nothing
        group.main(args=args, prog_name="arosctl", standalone_mode=False)
        return
    with sub.make_context(args[0], list(args[1:]), parent=ctx):
        pass


def main(argv: Sequence[str] | None = None, *, parse_only: bool = False, handle: SessionHandle | None = None) -> int:
    """Run the tool; return the exit status instead of exiting (for tests and the batch runner).

    `parse_only`: check the command line (as `run --check` does for commands that open ports of
    their own) and run nothing. `handle`: how the command reaches a robot (a batch's line: the
    batch's; default: a session of its own), given to the command as click's context object."""
    from arosctl.cli.boundary import report
    from arosctl.cli.session_handle import SessionHandle

    handle = handle if handle is not None else SessionHandle()

    args = list(sys.argv[1:] if argv is None else argv)
    if not args and not _completing():
        args = ["--help"]  # bare `arosctl`: the usage and the commands, not an error
    debug = "--debug" in args
    _register_for(args)
    command = _click_app()
    try:
        if parse_only:
            _parse(command, args)
            return ExitStatus.OK
        result = command.main(args=args, prog_name="arosctl", standalone_mode=False, obj=handle)
    except typer.TyperException as exc:  # usage errors and the like
        from arosctl.cli.boundary import current_place, error

        code = int(getattr(exc, "exit_code", ExitStatus.USAGE))
        error(_usage_message(exc))
        if code == ExitStatus.USAGE:
            info(f"  hint: {current_place().help_hint}")
        return code
    except ScriptChecked:
        return ExitStatus.OK
    except typer.Abort as exc:
        if isinstance(exc.__context__, EOFError):  # click's Abort also stands for an EOFError: not a Ctrl-C
            info(f"arosctl: error: unexpected end of input: {exc.__context__}")
            return ExitStatus.ERROR
        return ExitStatus.INTERRUPTED
    except BrokenPipeError:
        from arosctl.cli.boundary import stdout_closed

        return stdout_closed()
    except Exception as exc:
        if isinstance(exc, OSError) and _echo_failed(exc):  # click printing help (`--help > /dev/full`)
            from arosctl.cli.output import unwritable

            return report(unwritable(exc), debug=debug)
        return report(exc, debug=debug)
    except BaseException as exc:
        from arosctl.runtime.signals import Terminated

        if type(exc) is SystemExit and isinstance(exc.__context__, BrokenPipeError):
            from arosctl.cli.boundary import stdout_closed  # click's own answer to EPIPE is exit 1

            return stdout_closed()
        if isinstance(exc, Terminated | KeyboardInterrupt):
            return _interrupted(exc, handle)
        raise
    return int(result) if isinstance(result, int) else ExitStatus.OK


def _echo_failed(exc: OSError) -> bool:
    """Did `exc` come from click's `echo` writing its text (help, a version) to stdout?"""
    tb, last = exc.__traceback__, None
    while tb is not None:  # the innermost of click's frames: echo, when it was its write that failed
        if "click" in tb.tb_frame.f_code.co_filename:
            last = tb.tb_frame.f_code.co_name
        tb = tb.tb_next
    return last == "echo"


def _interrupted(exc: BaseException, handle: SessionHandle) -> int:
    """Print the signal's one line — unless a batch or the shell runs this command: then the
    signal goes on up to it, which ends (or, at the shell's prompt, survives) it and says so."""
    from arosctl.cli.session import interrupted_line
    from arosctl.runtime.signals import Suspended, suspend_now

    if handle.shared is not None:
        raise exc
    info(interrupted_line(exc, handle))
    if isinstance(exc, Suspended):
        suspend_now()  # Ctrl-Z's own action, once the robot is stopped; on `fg` the command has ended
    return ExitStatus.INTERRUPTED
