"""Keyboard teleoperation: keys in, VEL/RVEL commands out, with a deadman.

Two layouts. Arrows (default): ↑/↓ add or take a step of speed (below zero is reverse), ←/→ a
step of turn rate. ROS keyboard teleop (`--ros` or `L` to switch): u i o / j k l / m , . set
forward/turn directly, k stops, q/z scale the speeds. In both: Space always stops, e enables
the motors, E disables them, Esc leaves teleop (stopped), ? shows the keys; the dashboard views
are on 1–9 and 0 (the laser), and in the arrow layout also on the vendor demo's letters (s sonar,
p position, b bumpers, i I/O, o config, f flags, r packet log, a all, m map, l laser); + and -
zoom the map. The map is the view teleop starts in when there is a map or sonar to show (unless
a view was chosen). The keys, as `?` lists them, are a table in `keys.py`.

Space is the panic key: ESTOP (stop at maximum deceleration, PROTOCOL.md §6) and the set-points
zeroed; leaving teleop (Esc, Ctrl-C, a lost link) stops the same way. Ctrl-Z (a key here: the
terminal is raw) makes the same panic stop at once, then suspends the process as Ctrl-Z at the
shell's prompt does; on `fg` teleop is back at zero speed, latched or not. Terminals send no
key-release, so unless `latched` the robot is stopped when no drive key has arrived for
`deadman_s` (default 0.6 s: longer than the keyboard's auto-repeat delay, so holding a key keeps
it going) — at the normal deceleration, since it fires every time the user lets go.

Speeds are limited to a conservative default (the vendor library's keyboard drive: 400 mm/s,
24°/s), which --max-vel/--max-rvel or a profile's max_vel/max_rvel raise or lower, and never
above the robot's CONFIG maximum.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from arosctl.errors import LinkLost
from arosctl.ui.dashboard import VIEWS
from arosctl.ui.keys import GROUP_SEP, ROS_SCALE_PCT, STEP_RVEL_DEG_S, STEP_VEL_MM_S, help_text

DEADMAN_S = 0.6
DEFAULT_MAX_VEL = 400.0  # mm/s, as the vendor library's keyboard teleop
DEFAULT_MAX_RVEL = 24.0  # deg/s
VIEW_KEYS = {"s": "sonar", "p": "position", "b": "bumpers", "i": "io", "o": "config", "f": "flags", "r": "log",
             "a": "all", "m": "map", "l": "laser"}
DIGIT_VIEWS = {str(n + 1): v for n, v in enumerate(("all", "position", "sonar", "bumpers", "io", "flags", "config",
                                                     "log", "map"))} | {"0": "laser"}
ZOOM_KEYS = {"+": 1, "=": 1, "-": -1}
ROS_KEYS = {"u": (1, 1), "i": (1, 0), "o": (1, -1), "j": (0, 1), "k": (0, 0), "l": (0, -1), "m": (-1, -1),
            ",": (-1, 0), ".": (-1, 1)}
HELP, HELP_ROS = help_text(ros=False), help_text(ros=True)  # from the table the man page is made from


@dataclass
class TeleopLimits:
    max_vel: float
    max_rvel: float

    @classmethod
    def for_robot(cls, robot: Any, max_vel: float | None = None, max_rvel: float | None = None) -> TeleopLimits:
        cfg, model = robot.config, robot.model
        vel = float(model.max_vel_mm_s)
        rvel = float(model.max_rvel_deg_s)
        if cfg is not None:
            vel = min(vel, cfg.transvelmax_mm_s or vel)
            rvel = min(rvel, cfg.rotvelmax_deg_s or rvel)
        return cls(min(vel, max_vel or DEFAULT_MAX_VEL), min(rvel, max_rvel or DEFAULT_MAX_RVEL))


class TeleopController:
    """What each key does. `send(name, value)` goes to the robot; `now` comes from the caller."""

    def __init__(self, send: Callable[..., Any], limits: TeleopLimits, *, step_vel: float = STEP_VEL_MM_S,
                 step_rvel: float = STEP_RVEL_DEG_S,
                 deadman_s: float = DEADMAN_S, latched: bool = False, ros: bool = False) -> None:
        self.send = send
        self.limits = limits
        self.step_vel, self.step_rvel = step_vel, step_rvel
        self.deadman_s, self.latched, self.ros = deadman_s, latched, ros
        self.vel = 0.0
        self.rvel = 0.0
        self.ros_speed = min(300.0, limits.max_vel)
        self.ros_turn = min(30.0, limits.max_rvel)
        self.last_drive_key = 0.0
        self.view: str | None = None
        self.show_help = False
        self.leave = False
        self.suspend = False  # Ctrl-Z: the robot stopped, the process to be suspended
        self.message = ""

    def key(self, name: str, now: float) -> None:
        """Handle one key (prompt-toolkit key names: 'up', 'left', 'space', 'escape', or a character)."""
        if name == "space":
            self.emergency_stop("E-STOP: stopped at maximum deceleration")
            return
        if name == "escape":
            self.emergency_stop("left teleop")
            self.leave = True
            return
        if name == "c-z":
            self.emergency_stop("Ctrl-Z: stopped, at zero")  # short: the teleop line must fit 120 columns
            self.suspend = True
            return
        if name == "e":
            self.send("ENABLE", 1)
            self.message = "motors enabled"
            return
        if name == "E":
            self.stop("motors disabled")
            self.send("ENABLE", 0)
            return
        if name == "?":
            self.show_help = not self.show_help
            return
        if name == "L":
            self.ros = not self.ros
            self.stop("ROS layout" if self.ros else "arrow layout")
            return
        if name in DIGIT_VIEWS:
            self.view = DIGIT_VIEWS[name]
            return
        if self.ros:
            self._ros_key(name, now)
        else:
            self._arrow_key(name, now)

    def _arrow_key(self, name: str, now: float) -> None:
        step = {"up": (self.step_vel, 0.0), "down": (-self.step_vel, 0.0), "left": (0.0, self.step_rvel),
                "right": (0.0, -self.step_rvel)}.get(name)
        if step is None:
            if name in VIEW_KEYS:
                self.view = VIEW_KEYS[name]
            return
        self.vel += step[0]
        self.rvel += step[1]
        self._drive(now)

    def _ros_key(self, name: str, now: float) -> None:
        if name in ("q", "z"):
            f = 1 + ROS_SCALE_PCT / 100 if name == "q" else 1 / (1 + ROS_SCALE_PCT / 100)
            self.ros_speed = min(self.limits.max_vel, self.ros_speed * f)
            self.ros_turn = min(self.limits.max_rvel, self.ros_turn * f)
            self.message = f"speed {self.ros_speed:.0f} mm/s, turn {self.ros_turn:.0f}°/s"
            return
        if name not in ROS_KEYS:
            return
        lin, ang = ROS_KEYS[name]
        if (lin, ang) == (0, 0):
            self.stop("stopped")
            return
        self.vel, self.rvel = lin * self.ros_speed, ang * self.ros_turn
        self._drive(now)

    def _drive(self, now: float) -> None:
        lim = self.limits
        self.vel = max(-lim.max_vel, min(lim.max_vel, self.vel))
        self.rvel = max(-lim.max_rvel, min(lim.max_rvel, self.rvel))
        self.last_drive_key = now
        self.send("VEL", round(self.vel))
        self.send("RVEL", round(self.rvel))
        self.message = ""

    def stop(self, why: str = "") -> None:
        self.vel = self.rvel = 0.0
        self.send("VEL", 0)
        self.send("RVEL", 0)
        self.message = why

    def emergency_stop(self, why: str = "") -> None:
        """The panic stop: ESTOP (maximum deceleration), then zero set-points so that nothing
        resumes when the firmware lets the wheels go again."""
        from arosctl.protocol.session import EMERGENCY_STOP

        self.vel = self.rvel = 0.0
        for name, args in EMERGENCY_STOP:
            self.send(name, *args)
        self.message = why

    def tick(self, now: float) -> None:
        """The deadman: no drive key for `deadman_s` and not latched → stop."""
        if self.latched or (self.vel == 0 and self.rvel == 0):
            return
        if now - self.last_drive_key >= self.deadman_s:
            self.stop("deadman: no key, stopped")

    def status_line(self, motors_off: bool = False, measured: tuple[float, float] | None = None) -> str:
        """`motors_off`: the robot says its motors are disabled, so a speed asked for is not driven.
        `measured`: the robot's own speed and turn rate (its SIP), shown beside what was asked for."""
        mode = "latched" if self.latched else f"deadman {self.deadman_s:.1f} s"
        layout = "ROS keys" if self.ros else "arrows"
        vel, rot = f"vel {self.vel:+.0f} mm/s", f"rot {self.rvel:+.0f}°/s"
        if measured is not None:  # a robot stalled against a wall is asked for speed it does not make
            vel += f" (robot {measured[0]:+.0f})"
            rot += f" (robot {measured[1]:+.0f})"
        base = (f"TELEOP [{layout}, {mode}]  {vel}  {rot}  "
                f"(max {self.limits.max_vel:.0f}, {self.limits.max_rvel:.0f})")
        if motors_off:
            base += "  MOTORS OFF (e: on)"
        if self.message:
            base += f"  — {self.message}"
        return base

    def help_line(self, width: int = 80) -> str:
        """The keys, in lines of at most `width` columns (the narrowest terminal the screen is made
        for, by default), broken between groups of keys, never inside one."""
        lines: list[str] = []
        for group in (HELP_ROS if self.ros else HELP).split(GROUP_SEP):
            if lines and len(lines[-1]) + len(GROUP_SEP) + len(group) <= width:
                lines[-1] += GROUP_SEP + group
            else:
                lines.append(group)
        return "\n".join(lines)


def run_teleop(robot: Any, board: Any, controller: TeleopController, *, input: Any = None, output: Any = None) -> None:
    """The teleop screen: the dashboard, a status line, and the keys; returns when Esc is pressed."""
    import asyncio
    import time

    from prompt_toolkit.application import Application
    from prompt_toolkit.formatted_text import ANSI
    from prompt_toolkit.key_binding import KeyBindings
    from prompt_toolkit.keys import Keys
    from prompt_toolkit.layout import HSplit, Layout, Window
    from prompt_toolkit.layout.controls import FormattedTextControl

    from arosctl.ui.render_ansi import render_ansi

    kb = KeyBindings()
    app_ref: list[Any] = []

    def leave() -> None:
        if not app_ref[0].is_done:  # a second Esc (or Esc and a lost link) while leaving is no error
            app_ref[0].exit()

    def link_gone(exc: LinkLost | None = None) -> None:
        """The link died, under a command (a key, or the deadman's stop) or between them: leave,
        saying why. Raised into the event loop instead, it would stop the screen behind
        prompt-toolkit's "Press ENTER"."""
        controller.leave = True
        controller.message = f"link lost: {robot.lost}" if robot.lost else str(exc)
        leave()

    def failed(exc: Exception) -> None:
        """A bug under a key or the deadman ends the screen with it (the robot stopped on the way
        out). Left to prompt-toolkit, it would wait behind "Press ENTER" with the screen still."""
        if not app_ref[0].is_done:
            app_ref[0].exit(exception=exc)

    def handle(name: str) -> None:
        if controller.leave:
            return  # leaving already: the robot has been stopped
        try:
            controller.key(name, time.monotonic())
        except LinkLost as exc:
            link_gone(exc)
            return
        except Exception as exc:
            failed(exc)
            return
        if name in ZOOM_KEYS and board.map is not None:
            board.map.zoom(ZOOM_KEYS[name])
        if controller.view:
            board.view = controller.view
        if controller.suspend:
            from prompt_toolkit.application import run_in_terminal

            from arosctl.runtime.signals import suspend_now

            controller.suspend = False
            run_in_terminal(suspend_now)  # the screen is given back first, and redrawn on `fg`
        if controller.leave:
            leave()

    for key_name, key in (("up", Keys.Up), ("down", Keys.Down), ("left", Keys.Left), ("right", Keys.Right),
                          ("space", " "), ("escape", Keys.Escape)):
        kb.add(key)(lambda _e, n=key_name: handle(n))
    for ch in dict.fromkeys("eE?L1234567890spbiofraujklm,.qz+=-"):
        kb.add(ch)(lambda _e, c=ch: handle(c))

    @kb.add("c-c")
    def _ctrl_c(_e: Any) -> None:
        handle("escape")

    @kb.add("c-z")
    def _ctrl_z(_e: Any) -> None:
        handle("c-z")

    def dashboard_text() -> Any:
        size = app_ref[0].output.get_size() if app_ref else None
        width, height = (size.columns, size.rows) if size else (80, 24)
        sip = robot.latest_sip
        motors_off = sip is not None and not sip.motors_enabled
        measured = None if sip is None else (sip.vel_mm_s, sip.rotvel_deg_s)
        board.teleop_line = (controller.status_line(motors_off, measured)
                             + ("\n" + controller.help_line() if controller.show_help else ""))
        return ANSI(render_ansi(board.render(width, height), width))

    body = Window(FormattedTextControl(dashboard_text), wrap_lines=False)
    # erase_when_done: the last frame (a screenful of braille) leaves no copy in the scrollback; the
    # shell prints one line instead, saying how teleop ended.
    app: Application[None] = Application(layout=Layout(HSplit([body])), key_bindings=kb, full_screen=False,
                                         refresh_interval=0.1, input=input, output=output, erase_when_done=True)
    app.ttimeoutlen = 0.05  # Esc must act at once, not wait for an escape sequence
    app_ref.append(app)

    async def deadman() -> None:
        while True:
            await asyncio.sleep(0.05)
            try:
                controller.tick(time.monotonic())
            except LinkLost as exc:
                link_gone(exc)
                return
            except Exception as exc:
                failed(exc)
                return
            if robot.lost:
                link_gone()
                return

    def start() -> None:
        app.create_background_task(deadman())

    before = board.view
    if not board.view_chosen and board.map is not None and board.map.useful:
        board.view = "map"
    try:
        app.run(pre_run=start)
    finally:
        if not board.view_chosen and controller.view is None:
            board.view = before
        board.teleop_line = ""
        if robot.lost is None and not controller.leave:  # Esc and Ctrl-C have stopped it already
            controller.emergency_stop(controller.message)  # an error on the way out: the panic stop too


def views() -> tuple[str, ...]:
    return VIEWS
