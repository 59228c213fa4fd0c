"""The interactive shell (`arosctl shell`): a front end beside the command line, over one robot session.

Every CLI command works at the prompt with the same syntax (lines go through the same Typer app
as the command line, via `cli.batch`), plus the shell's own words: connect [PORT], disconnect,
teleop [--ros] [--latched], view NAME, get FIELD, help [COMMAND], exit. The dashboard is the
prompt's bottom toolbar, redrawn by prompt-toolkit at 10 Hz from state the session's listener
keeps — no thread ever prints to the terminal. Without a terminal on stdin the shell reads
lines like `arosctl run -` and never touches prompt-toolkit.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterable, Iterator
from typing import Any

from prompt_toolkit.completion import Completer, Completion

from arosctl.cli.boundary import error
from arosctl.cli.exitcodes import ExitStatus
from arosctl.cli.output import info
from arosctl.cli.session_handle import SessionHandle
from arosctl.cli.shell_words import PROMPT_KEYS, SHELL_WORD_HELP, SHELL_WORDS, usage_of

CTRL_C_WINDOW_S = 2.0


class Shell:
    def __init__(self, conn: Any, *, max_vel: float | None = None, max_rvel: float | None = None,
                 deadman_s: float = 0.6, latched: bool = False, ros: bool = False, walls: Any = None,
                 start: tuple[float, float, float] | None = None) -> None:
        self.conn = conn
        self.robot: Any = None
        self.board: Any = None
        self.port: str | None = conn.port  # where `connect` goes back to; auto-detected only while None
        self.teleop_options: dict[str, Any] = dict(max_vel=max_vel, max_rvel=max_rvel, deadman_s=deadman_s,
                                                   latched=latched, ros=ros)
        self.interactive = False
        self.after_teleop = False  # teleop has just ended and nothing has been typed at the prompt since
        self.drop_teleop_keys = False  # teleop ended by itself: arrows are its, until something else is typed
        self._echo_attrs: list[Any] | None = None  # the terminal's modes while its echo is held off
        self.keep_going = False  # piped input: go on after a failing line (the first failure's code at the end)
        self.batch_verbose: int | None = None  # reading piped lines: the -v count (see `batch_output`)
        self.last_code = 0  # the last command's exit status
        self.walls, self.start = walls, start  # for the map view
        self.view: str | None = None  # the dashboard view last shown or chosen: a new session keeps it
        self.map_span: float | None = None

    # ---- session --------------------------------------------------------------------------------

    def connect(self, port: str | None = None) -> None:
        from arosctl.cli.options import check_port
        from arosctl.runtime.connect import start_robot

        check_port(port)  # a port that cannot be right leaves the robot connected now as it is
        target = port if port is not None else self.port
        if self.robot is not None and self.robot.lost is None and not self._maybe_connected_to(target):
            # Another robot: the one connected now is stopped, and kept until the new one answers,
            # so that a port that fails to open (refused, no robot, busy) leaves the user where they were.
            self.robot.stop()
            new = start_robot(self.conn.settings(port=target), self.conn.say)
            self.disconnect()
        else:  # (perhaps) the same robot: it takes one client, so this session ends first
            if self.robot is not None:
                self.disconnect()
            new = start_robot(self.conn.settings(port=target), self.conn.say)
        self.robot = new
        if self.conn.verbose:
            from arosctl.runtime.connect import details_of

            for note in details_of(new.link):  # sim://: where its robot starts
                self.conn.say(f"arosctl: {note}")
        if self.walls is not None:  # `drive --to` in this shell plans on the shell's map
            from arosctl.runtime.placement import origin_from_start, remember

            remember(new, self.walls, origin_from_start(self.start, new.pose))
        if self.port is None or self.port.strip().lower() == "auto":  # one was found: from now on, that one
            self.port = port if port is not None else self.robot.link.target
        ident = self.robot.identity
        self.conn.say(f"arosctl: connected to {ident.name!r} ({ident.subclass}) on {self.robot.link.description}")
        if self.interactive:
            from arosctl.ui.dashboard import Dashboard
            from arosctl.ui.mapview import for_session

            self.board = Dashboard(self.robot)
            self.board.map = for_session(self.robot, self.walls, self.start)
            if self.view is not None:
                self.board.view, self.board.view_chosen = self.view, True
            if self.map_span is not None and self.board.map is not None:
                self.board.map.set_span(self.map_span)

    def _maybe_connected_to(self, port: str | None) -> bool:
        """Whether `port` may name the robot connected now (auto-detection may find it again; a
        TCP port number or a serial device it has; each `sim://` is a robot of its own)."""
        from arosctl.links.resolve import parse_port

        new = parse_port(port)
        now = parse_port(self.robot.link.target)
        if new.auto:
            return True
        if new.kind != now.kind or new.kind == "sim":
            return False
        if new.kind == "tcp":
            return new.tcp_port == now.tcp_port
        if new.kind == "serial":
            return os.path.realpath(new.target) == os.path.realpath(now.target)
        return new.target == now.target

    def disconnect(self) -> None:
        """The safe close: stop, disable motors we enabled, CLOSE."""
        if self.board is not None:
            if self.board.view_chosen or self.board.view != "all":
                self.view = self.board.view
            self.board.close()
            if self.board.map is not None:
                self.board.map.close()
            self.board = None
        if self.robot is not None:
            from arosctl.cli.session import close_outcome, note_closed, say_lost

            robot, self.robot = self.robot, None
            robot.close()
            note_closed(robot, self.conn.handle)
            if robot.lost is not None:
                say_lost(robot)
            else:
                self.conn.say(f"arosctl: disconnected ({close_outcome(robot)})")

    def close_if_lost(self) -> None:
        """A lost link ends the session: whatever can still be sent goes out, the port is closed,
        and the user is told what could not be done."""
        if self.robot is not None and self.robot.lost:
            if self.last_code != ExitStatus.LINK_LOST:  # else the failed command has just said why
                info(f"arosctl: link lost: {self.robot.lost}")
            self.disconnect()

    def prompt_text(self) -> str:
        r = self.robot
        if r is None:
            return "aros[disconnected]> "
        scheme, _, rest = r.link.target.rpartition("://")
        # A simulator's URL says the model and options, which the prompt shows already or not at all.
        where = "sim" if scheme == "sim" else rest or scheme
        state = "LOST " if r.lost else ""
        return f"aros[{state}{r.model.subclass}@{where}]> "

    # ---- commands ---------------------------------------------------------------------------

    def execute(self, line: str) -> int:
        from arosctl.cli.boundary import SHELL_HELP_HINT, place

        with place(help_hint=SHELL_HELP_HINT):
            self.last_code = self._execute(line)
        return self.last_code

    def _execute(self, line: str) -> int:
        from arosctl.cli.batch import ExitRequested, check_exit, run_line, split_line, unknown_command

        words = split_line(line)
        if words is None:
            return ExitStatus.USAGE
        if not words:
            return ExitStatus.OK
        head, rest = words[0].lower(), words[1:]
        bad = unknown_command(head, SHELL_WORDS) if not head.startswith("-") else None
        if bad is not None:
            return bad
        try:
            check_exit(words)
            if head == "connect":
                self.connect(rest[0] if rest else None)
                return ExitStatus.OK
            if head == "disconnect":
                self.disconnect()
                return ExitStatus.OK
            if head == "help":
                return self.help(rest)
            if head == "view":
                return self.set_view(rest)
            if head == "get":
                return self.get(rest)
            if head == "teleop":
                return self.teleop(rest)
        except ExitRequested:
            raise
        except Exception as exc:
            from arosctl.cli.boundary import report

            return report(exc, debug=self.conn.debug)
        if self.robot is not None:
            return run_line(line, self.robot, self.batch_verbose)
        from arosctl.cli.main import COMMAND_MODULES, runs_in_batch

        if head not in COMMAND_MODULES or not runs_in_batch(head):
            error("not connected (use 'connect [PORT]')")
            return ExitStatus.USAGE
        from arosctl.cli.session import offline

        return _run_unshared(words, offline())  # decode, ports, send --dry-run… work; opening a port refuses

    def help(self, rest: list[str]) -> int:
        import shutil
        import textwrap

        width = max(40, shutil.get_terminal_size().columns - 1)
        if rest:
            from arosctl.cli.batch import unknown_command

            word = rest[0].lower()
            if word in SHELL_WORD_HELP:
                print(textwrap.fill(SHELL_WORD_HELP[word], width, subsequent_indent="    ", break_on_hyphens=False))
                return ExitStatus.OK
            bad = unknown_command(word, SHELL_WORDS)
            return bad if bad is not None else _run_unshared([word, "--help"])
        for head, text in (
                ("shell words:", ", ".join(usage_of(word) for word in SHELL_WORD_HELP if word != "quit")),
                ("commands:", " ".join(cli_command_names())),
                ("keys:", PROMPT_KEYS)):
            # Broken between the items, never inside one ("view" on one line, its views on the next).
            whole = ", ".join(item.replace(" ", "\xa0") for item in text.split(", ")) if ", " in text else text
            print(textwrap.fill(whole, width, initial_indent=f"{head:<13}", subsequent_indent=" " * 13,
                                break_on_hyphens=False, break_long_words=False).replace("\xa0", " "))
        return ExitStatus.OK

    def set_view(self, rest: list[str]) -> int:
        from arosctl.ui.dashboard import VIEWS

        if not rest or rest[0] not in VIEWS or len(rest) > (2 if rest[0] == "map" else 1):
            error(f"usage: view {'|'.join(VIEWS)} (map takes a span, e.g. 'view map 5m')")
            return ExitStatus.USAGE
        if len(rest) == 2:
            from arosctl.ui.mapview import parse_span

            try:
                span = parse_span(rest[1])
            except ValueError:
                error(f"bad map span {rest[1]!r} (e.g. 5m, 500cm, 20)")
                return ExitStatus.USAGE
            self.map_span = span
            if self.board is not None and self.board.map is not None:
                self.board.map.set_span(span)
        self.view = rest[0]  # kept for the next session too, when there is none now
        if self.board is not None:
            self.board.view = rest[0]
            self.board.view_chosen = True
        return ExitStatus.OK

    def get(self, rest: list[str]) -> int:
        if self.robot is None:
            error("not connected (use 'connect [PORT]')")
            return ExitStatus.USAGE
        from arosctl.cli.session import first_sip

        sip = first_sip(self.robot)
        if sip is None:
            error("no SIP yet")
            return ExitStatus.ERROR
        data = sip.to_json()
        pose = self.robot.pose
        if pose is not None:  # where the robot is, as the dashboard shows it, not the SIP's 15-bit counters
            data["x_mm"], data["y_mm"] = round(pose.x_mm, 1), round(pose.y_mm, 1)
        fields = rest or sorted(k for k in data if k not in ("raw",))
        for f in fields:
            if f not in data and f not in data["raw"]:
                error(f"no SIP field {f!r}")
                return ExitStatus.USAGE
            print(f"{f} = {data.get(f, data['raw'].get(f))}")
        return ExitStatus.OK

    def teleop(self, rest: list[str]) -> int:
        from arosctl.ui.teleop import TeleopController, TeleopLimits, run_teleop

        if not self.interactive:
            error("teleop needs a terminal")
            return ExitStatus.USAGE
        if self.robot is None:
            error("not connected (use 'connect [PORT]')")
            return ExitStatus.USAGE
        o = dict(self.teleop_options)
        if "--ros" in rest:
            o["ros"] = True
        if "--latched" in rest:
            o["latched"] = True
        limits = TeleopLimits.for_robot(self.robot, o.pop("max_vel"), o.pop("max_rvel"))
        controller = TeleopController(self.robot.send, limits, **o)
        self.hold_echo()
        run_teleop(self.robot, self.board, controller)
        self.after_teleop = True
        if self.robot.lost is not None:
            # Teleop ended under the user's fingers: the keys still coming were meant for it (a held
            # arrow would browse the history at the prompt, one Enter from running a recalled line).
            self.drop_teleop_keys = True
            _discard_typed_input()
        if self.robot.lost is not None:  # said once: close_if_lost then closes the session without repeating it
            error(f"link lost: {self.robot.lost}")
            return ExitStatus.LINK_LOST
        print(controller.message or "left teleop (stopped)")
        return ExitStatus.OK

    def hold_echo(self) -> None:
        """No echo from teleop's start until the prompt after it has read a line (`echo_again`).

        Between two prompt-toolkit applications (the prompt, teleop, the prompt again) the terminal
        is in cooked mode for a moment. A key typed then (text right after Esc) was echoed by the
        line discipline, and the prompt drew itself over the echo, at a column it no longer knew:
        the line on the screen was not the line being edited. The keys are still read, by the
        prompt; only the echo is held."""
        import termios

        if self._echo_attrs is not None:
            return
        try:
            fd = sys.stdin.fileno()
            attrs = termios.tcgetattr(fd)
            quiet = [*attrs[:3], attrs[3] & ~termios.ECHO, *attrs[4:]]
            termios.tcsetattr(fd, termios.TCSANOW, quiet)
        except (OSError, ValueError, termios.error):
            return  # not a terminal: nothing echoes
        self._echo_attrs = attrs

    def echo_again(self) -> None:
        import termios

        if self._echo_attrs is None:
            return
        attrs, self._echo_attrs = self._echo_attrs, None
        try:
            termios.tcsetattr(sys.stdin.fileno(), termios.TCSANOW, attrs)
        except (OSError, ValueError, termios.error):
            pass

    # ---- the two ways of reading commands ----------------------------------------------------

    def run_piped(self, lines: Iterable[str], source: str = "<stdin>") -> int:
        """Lines without a terminal: as `arosctl run -` (stop at the first failing line, unless
        --keep-going), with the shell's own words too; read as they come, so not checked first."""
        from arosctl.cli.batch import run_lines

        def execute(line: str) -> int:
            code = self.execute(line)
            self.close_if_lost()
            return code

        echo = (lambda line: self.conn.say(f"arosctl> {line}")) if self.conn.verbose else None
        self.batch_verbose = self.conn.verbose  # piped: the lines' stdout is data only (`batch_output`)
        try:
            return run_lines(lines, execute, echo=echo, keep_going=self.keep_going, source=source)
        finally:
            self.batch_verbose = None

    def run_interactive(self, initial: list[str]) -> int:
        from prompt_toolkit import PromptSession
        from prompt_toolkit.filters import Condition
        from prompt_toolkit.formatted_text import ANSI
        from prompt_toolkit.key_binding import KeyBindings
        from prompt_toolkit.styles import Style

        from arosctl.ui.render_ansi import render_ansi

        keys = KeyBindings()

        @keys.add("escape", eager=True, filter=Condition(lambda: self.after_teleop))
        def _stray_escape(_event: Any) -> None:
            """An Esc at the prompt before anything is typed after teleop is teleop's (a second press on
            the way out, read by the prompt): dropped, not the start of an Alt-key with the next key."""

        @keys.add("c-z")
        def _suspend(event: Any) -> None:
            """Ctrl-Z at the prompt (a key: the terminal is raw): the robot stopped, then suspended;
            on `fg` the prompt is drawn again whole, and nothing moves by itself."""
            from prompt_toolkit.application import run_in_terminal

            run_in_terminal(self.suspend)

        @keys.add("up", eager=True, filter=Condition(lambda: self.drop_teleop_keys))
        @keys.add("down", eager=True, filter=Condition(lambda: self.drop_teleop_keys))
        @keys.add("left", eager=True, filter=Condition(lambda: self.drop_teleop_keys))
        @keys.add("right", eager=True, filter=Condition(lambda: self.drop_teleop_keys))
        def _teleops_arrow(_event: Any) -> None:
            """An arrow still held when teleop ended by itself (a lost link) was a drive key."""

        from arosctl.cli.history import open_history
        from arosctl.cli.output import info

        session: PromptSession[str] = PromptSession(history=open_history(info), completer=ShellCompleter(self),
                                                    complete_while_typing=False, refresh_interval=0.1,
                                                    key_bindings=keys,
                                                    style=Style.from_dict({"bottom-toolbar": "noreverse"}))

        def typed(_buffer: Any) -> None:
            self.after_teleop = self.drop_teleop_keys = False

        session.default_buffer.on_text_changed += typed

        def toolbar() -> Any:
            """The dashboard under the prompt, in about half the screen: a board as tall as the screen
            (the map fills what it is given) would push the last command's output off it."""
            if self.board is None:
                return ""
            from arosctl.ui.dashboard import prompt_rows

            size = session.app.output.get_size()
            return ANSI(render_ansi(self.board.render(size.columns, prompt_rows(size.rows)), size.columns))

        try:
            return self._read_lines(session, toolbar, initial)
        finally:
            self.echo_again()

    def _read_lines(self, session: Any, toolbar: Any, initial: list[str]) -> int:
        from arosctl.cli.batch import ExitRequested
        from arosctl.runtime.signals import Suspended, release

        try:
            for line in initial:
                print(f"{self.prompt_text()}{line}")
                self.execute_interruptible(line)
                self.close_if_lost()
        except ExitRequested as req:
            return req.code
        last_ctrl_c = 0.0
        while True:
            self.close_if_lost()
            try:
                line = session.prompt(self.prompt_text, bottom_toolbar=toolbar)
                self.after_teleop = self.drop_teleop_keys = False
            except KeyboardInterrupt:
                if self.robot is not None and self.robot.lost is None:
                    self.robot.stop()
                now = time.monotonic()
                if now - last_ctrl_c < CTRL_C_WINDOW_S:
                    return ExitStatus.OK
                last_ctrl_c = now
                print("(robot stopped; Ctrl-C again to exit)")
                continue
            except EOFError:
                return ExitStatus.OK
            except Suspended:  # `kill -TSTP` from outside (typed, Ctrl-Z is a key here: `_suspend`)
                self.suspend()
                release()
                continue
            finally:
                self.echo_again()  # the prompt has the keys again: the command's own output and typing echo
            try:
                self.execute_interruptible(line)
            except ExitRequested as req:
                return req.code

    def suspend(self) -> None:
        """Ctrl-Z as a key (the prompt, teleop): the panic stop, then the process suspended for real."""
        from arosctl.cli.session import halt_on_interrupt
        from arosctl.runtime.signals import suspend_now

        done = "nothing was connected" if self.robot is None else halt_on_interrupt(self.robot)
        info(f"arosctl: suspended (Ctrl-Z); {done}")
        suspend_now()

    def execute_interruptible(self, line: str) -> int:
        """At the prompt, Ctrl-C ends the command (the robot stopped), not the shell."""
        from arosctl.runtime.signals import Suspended, Terminated, release, suspend_now

        try:
            code = self.execute(line)
        except (KeyboardInterrupt, Terminated) as exc:
            import signal

            from arosctl.cli.session import halt_on_interrupt

            if isinstance(exc, Terminated) and exc.signum not in (signal.SIGINT, signal.SIGTSTP):
                raise  # SIGTERM, SIGHUP: the shell ends

            done = "nothing was connected" if self.robot is None else halt_on_interrupt(self.robot)
            if isinstance(exc, Suspended):
                info(f"arosctl: interrupted (SIGTSTP, suspended); {done}")
                suspend_now()  # on `fg`: back at the prompt, the robot standing
            else:
                info(f"arosctl: interrupted (SIGINT); {done}")
            code = ExitStatus.INTERRUPTED
        release()  # survived: at the prompt the next signal counts again
        return code


def _discard_typed_input() -> None:
    """Drop the keys typed and not yet handled: those the terminal holds, and those prompt-toolkit
    read ahead for the next prompt."""
    import termios

    from prompt_toolkit.application.current import get_app_session
    from prompt_toolkit.input.typeahead import clear_typeahead

    clear_typeahead(get_app_session().input)
    try:
        termios.tcflush(sys.stdin.fileno(), termios.TCIFLUSH)
    except (OSError, ValueError, termios.error):
        pass  # not a terminal: nothing is held


def _run_unshared(words: list[str], handle: SessionHandle | None = None) -> int:
    from arosctl.cli.main import main

    return main(words, handle=handle)


_COMMAND_CACHE: dict[str, list[str]] = {}


def cli_command_names() -> list[str]:
    from arosctl.cli.main import all_commands, runs_in_batch

    if not _COMMAND_CACHE:
        group: Any = all_commands()
        for name, cmd in sorted(group.commands.items()):
            opts = [o for p in cmd.params for o in getattr(p, "opts", []) if o.startswith("--")]
            _COMMAND_CACHE[name] = opts
    return [n for n in _COMMAND_CACHE if runs_in_batch(n)]


def _sip_fields() -> list[str]:
    from arosctl.protocol.sip import Sip, SipRaw

    names = [f for f in Sip._fields if f not in ("raw", "sonar")] + ["sonar_mm"]
    return names + [f for f in SipRaw._fields if f not in names]


class ShellCompleter(Completer):
    """Commands, their options, protocol command names after `send`, views, SIP field names."""

    def __init__(self, shell: Shell) -> None:
        super().__init__()
        self.shell = shell

    def candidates(self, words: list[str], current: str) -> list[str]:
        from arosctl.protocol.command_table import all_names
        from arosctl.ui.dashboard import VIEWS

        if not words:
            return [*SHELL_WORDS, *cli_command_names()]
        head = words[0]
        if current.startswith("-"):
            from arosctl.cli.session import SESSION_OPTIONS

            refused = {f"--{name}" for name in SESSION_OPTIONS}  # a line runs on the shell's own session
            opts = [o for o in (_COMMAND_CACHE.get(head, []) if cli_command_names() else []) if o not in refused]
            return [*opts, *(["--ros", "--latched"] if head == "teleop" else [])]
        if head == "send" and len(words) == 1:
            return all_names()
        if head == "view":
            return list(VIEWS)
        if head == "get":
            return _sip_fields()
        if head == "help":
            return [*SHELL_WORD_HELP, *cli_command_names()]
        return []

    def get_completions(self, document: Any, complete_event: Any) -> Iterator[Completion]:
        text = document.text_before_cursor
        words = text.split()
        current = "" if text.endswith(" ") or not words else words.pop()
        for c in self.candidates(words, current):
            if c.lower().startswith(current.lower()):
                yield Completion(c, start_position=-len(current))
