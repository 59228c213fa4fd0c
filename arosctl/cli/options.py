"""Options declared once and shared by every subcommand (env vars `AROSCTL_*`).

`@connection_options` adds the connection options (--port, --baud, --model, --timeout,
--capture, -v/-q, --debug) to a command's signature and hands the command one `Connection`
with their values, so no command declares them itself and they mean the same everywhere.
"""

from __future__ import annotations

import functools
import inspect
import typing
from collections.abc import Callable
from typing import Annotated, Any

import typer

from arosctl.cli import complete
from arosctl.cli.output import info
from arosctl.cli.session_handle import SessionHandle, current_handle

JsonOpt = Annotated[bool, typer.Option("--json", help="Machine-readable output: one JSON object per line.")]
ModelOpt = Annotated[
    str,
    typer.Option("--model", "-m", envvar="AROSCTL_MODEL", help="Robot model for unit conversion (e.g. p3dx-sh).",
                 autocompletion=complete.model_names),
]
DebugOpt = Annotated[bool, typer.Option("--debug", help="Show tracebacks for errors.")]


def check_port(port: str | None) -> None:
    """A --port (or the shell's `connect PORT`) that cannot be right, refused before anything is
    said or opened: its form, and for `sim://` the robot it describes."""
    from arosctl.links.resolve import parse_port

    spec = parse_port(port)
    if spec.kind == "sim":
        from arosctl.sim.protocol_sim import parse_sim_url  # the simulator is what opens next

        parse_sim_url(spec.target)


class Connection:
    """The connection options' values, completed from the config file. (A plain class, not a
    dataclass: defining a dataclass costs a one-shot command half a millisecond, and importing
    `dataclasses` another.)"""

    def __init__(self, port: str | None, baud: str | None, model: str | None, timeout: float | None,
                 capture: str | None, verbose: int, quiet: bool, debug: bool, profile: str | None = None,
                 limits: dict[str, float] | None = None, handle: SessionHandle | None = None) -> None:
        self.handle = handle if handle is not None else SessionHandle()  # how this command reaches a robot
        self.port, self.baud, self.model, self.timeout, self.capture = port, baud, model, timeout, capture
        self.verbose, self.quiet, self.debug, self.profile = verbose, quiet, debug, profile
        self.limits: dict[str, float] = {} if limits is None else limits  # teleop limits a profile may set
        self._fill_from_config()

    def __repr__(self) -> str:
        return (f"Connection(port={self.port!r}, baud={self.baud!r}, model={self.model!r}, timeout={self.timeout!r}, "
                f"capture={self.capture!r}, verbose={self.verbose!r}, quiet={self.quiet!r}, debug={self.debug!r}, "
                f"profile={self.profile!r}, limits={self.limits!r})")

    def _fill_from_config(self) -> None:
        """Fill what the command line and environment left unset from the config file."""
        from arosctl.runtime.profiles import LIMIT_KEYS, config_is_explicit, config_path, load_settings

        if self.profile is None and not config_is_explicit() and not config_path().is_file():
            return
        path = config_path()
        for key, value in load_settings(self.profile).items():
            if key in LIMIT_KEYS:
                self.limits[key] = _limit(value, key, path)
            elif getattr(self, key) is None:
                setattr(self, key, None if value is None else (str(value) if key != "timeout" else
                                                               _limit(value, key, path)))

    def check(self) -> None:
        """Everything about the connection that can be wrong without opening it: raise now, so
        that a bad value never costs a handshake (exit 2 for usage, 7 for files)."""
        import os

        from arosctl.errors import BadFile
        from arosctl.links.resolve import parse_baud
        from arosctl.protocol.models import get_model

        check_port(self.port)
        parse_baud(self.baud)
        if self.model is not None:
            get_model(self.model)
        if self.capture:
            where = os.path.dirname(os.path.abspath(self.capture))
            if not os.path.isdir(where):
                raise BadFile(f"cannot write capture {self.capture}: no directory {where}")
            if not os.access(where, os.W_OK | os.X_OK) or os.path.isdir(self.capture):
                raise BadFile(f"cannot write capture {self.capture}: not a writable file")

    def say(self, message: str) -> None:
        """A progress message on stderr (suppressed by -q, except that a port was auto-detected:
        which robot is being talked to must never be a surprise)."""
        from arosctl.runtime.connect import AUTO_DETECTED

        if not self.quiet or message.endswith(AUTO_DETECTED):
            info(message)

    @property
    def connect_timeout(self) -> float:
        return 5.0 if self.timeout is None else self.timeout

    def settings(self, **overrides: Any) -> Any:
        """What opening the port needs; every command opens its port with these (the shell's
        disconnected state refuses here, before anything is opened)."""
        from arosctl.runtime.connect import ConnectSettings

        if self.handle.offline:
            from arosctl.errors import BadArgument

            raise BadArgument("not connected (use 'connect [PORT]')")

        base: dict[str, Any] = dict(port=self.port, baud=self.baud or "9600", timeout=self.connect_timeout,
                                    model=self.model, capture=self.capture)
        base.update(overrides)
        return ConnectSettings(**base)


_CONNECTION_PARAMS: dict[str, tuple[Any, Any]] = {
    "port": (Annotated[str | None, typer.Option(
        "--port", "-p", envvar="AROSCTL_PORT", show_envvar=True, autocompletion=complete.port_names,
        help="Serial device, HOST:PORT, tcp://HOST:PORT, a pyserial URL, or sim://[MODEL]. "
             "Default: localhost:8101, else the only USB serial port.")], None),
    "baud": (Annotated[str | None, typer.Option(
        "--baud", "-b", envvar="AROSCTL_BAUD", help="Serial baud rate (default 9600), or 'auto' to find it.")], None),
    "model": (Annotated[str | None, typer.Option(
        "--model", "-m", envvar="AROSCTL_MODEL", autocompletion=complete.model_names,
        help="Force a robot model (default: chosen from the robot's subclass).")], None),
    "timeout": (Annotated[float | None, typer.Option(
        "--timeout", envvar="AROSCTL_TIMEOUT", min=0.1,
        help="Seconds to wait for the robot to answer (default 5), and for a motion to finish.")], None),
    "capture": (Annotated[str | None, typer.Option(
        "--capture", envvar="AROSCTL_CAPTURE", help="Record every packet both ways to this .aroslog file.")], None),
    "verbose": (Annotated[int, typer.Option("--verbose", "-v", count=True, help="More messages on stderr.")], 0),
    "quiet": (Annotated[bool, typer.Option("--quiet", "-q", help="Only errors on stderr.")], False),
    "debug": (Annotated[bool, typer.Option("--debug", help="Show tracebacks for errors.")], False),
    "profile": (Annotated[str | None, typer.Option(
        "--profile", envvar="AROSCTL_PROFILE", help="Use a named profile from the config file.")], None),
}


def connection_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Give `fn(conn: Connection, …)` the shared connection options."""
    hints = typing.get_type_hints(fn, include_extras=True)
    sig = inspect.signature(fn)
    params = [p.replace(annotation=hints.get(p.name, p.annotation)) for p in sig.parameters.values()
              if p.name != "conn"]
    for name, (annotation, default) in _CONNECTION_PARAMS.items():
        params.append(inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=default, annotation=annotation))

    flags = {p.name: _flag_of(p) for p in params}

    @functools.wraps(fn)
    def wrapper(**kwargs: Any) -> Any:
        check_finite(kwargs, flags)
        conn = Connection(**{name: kwargs.pop(name) for name in _CONNECTION_PARAMS}, handle=current_handle())
        conn.check()
        try:
            return fn(conn=conn, **kwargs)
        except KeyboardInterrupt:
            from arosctl.runtime.signals import sigint

            raise sigint() from None

    wrapper.__signature__ = sig.replace(parameters=params)  # type: ignore[attr-defined]
    wrapper.takes_connection = True  # type: ignore[attr-defined]  # (the man pages ask `takes_connection`)
    wrapper.__annotations__ = {p.name: p.annotation for p in params}
    del wrapper.__wrapped__  # typer must see the new signature, not the original
    return wrapper


def takes_connection(callback: Any) -> bool:
    """Whether a command's callback has the connection options (is made by `connection_options`):
    a command's own --model or -q is no connection option, whatever its parameter's name."""
    while callback is not None:
        if getattr(callback, "takes_connection", False):
            return True
        callback = getattr(callback, "__wrapped__", None)
    return False


def _limit(value: Any, key: str, path: Any) -> float:
    import math

    from arosctl.errors import BadFile

    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number) or number <= 0 or isinstance(value, bool):
        raise BadFile(f"{path}: {key} = {value!r}: give a positive number")
    return number


def _flag_of(param: inspect.Parameter) -> str:
    for meta in getattr(param.annotation, "__metadata__", ()):
        # Inside Annotated, typer.Option("--for", …) keeps its first name as `default`
        names = [getattr(meta, "default", None), *(getattr(meta, "param_decls", None) or ())]
        decls = [d for d in names if isinstance(d, str) and d.startswith("--")]
        if decls:
            return decls[0]
    return "--" + param.name.replace("_", "-")


def check_finite(kwargs: dict[str, Any], flags: dict[str, str]) -> None:
    """`nan` and `inf` parse as floats but are no distance, speed or time: a usage error, before
    any port is opened."""
    import math

    from arosctl.errors import BadArgument

    for name, value in kwargs.items():
        if isinstance(value, float) and not math.isfinite(value):
            raise BadArgument(f"{flags.get(name, name)}: {value} is not a finite number")
