"""The live dashboard: rich renderables built from a robot's decoded SIPs.

`Dashboard` listens to a `LiveRobot`, keeps the latest values (and when each changed, so fresh
changes can be highlighted, and how old each sonar reading is) and renders one of its views:
all, position, sonar, laser, bumpers, io, flags, config, log, and map when a `MapView` is attached
(`board.map`, see `mapview.py`). The same object drives `status --watch`,
`sonar-poll` on a terminal and the shell's panel; the renderers never print themselves.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from typing import Any

from rich.cells import cell_len
from rich.console import Group, RenderableType
from rich.segment import Segment, Segments
from rich.table import Table
from rich.text import Text

from arosctl.protocol import session as s
from arosctl.protocol.laser_scan import LaserScan
from arosctl.protocol.packet_types import SIM_LASER, SIM_LASER_EXT
from arosctl.protocol.sip import FLAG_ESTALL, FLAG_FAR_LEDGE, FLAG_JOY_BUTTON, FLAG_NEAR_LEDGE, Sip

VIEWS = ("all", "position", "sonar", "laser", "bumpers", "io", "flags", "config", "log", "map")
HIGHLIGHT_S = 0.6
LASER_TYPES = frozenset((SIM_LASER, SIM_LASER_EXT))
HEAD_SEP = "  "
PORT_MIN = 32  # a port is elided to no fewer cells before the header drops something else


def prompt_rows(rows: int) -> int:
    """The height to render the board at under the shell's prompt, on a terminal of `rows`: about
    half of it, so that the last command's output stays in view above the prompt (teleop, with no
    output to keep, renders at the full height)."""
    return min(rows, max(8, (rows + 1) // 2))


class Dashboard:
    def __init__(self, robot: Any, clock: Any = time.monotonic) -> None:
        self.robot = robot
        self.clock = clock
        self.view = "all"
        self.sip: Sip | None = None
        self.sip_at = 0.0
        self.sonar: dict[int, tuple[int, float]] = {}
        self.scan: LaserScan | None = robot.latest_scan
        self.scan_at = 0.0
        self.changed: dict[str, float] = {}
        self.log: deque[str] = deque(maxlen=200)
        self.teleop_line = ""
        self.map: Any = None  # a MapView, drawn by the map view
        self.view_chosen = False  # the user picked a view (teleop then keeps it)
        self._lock = threading.Lock()
        self._remove = robot.add_listener(self.on_event)
        if robot.latest_sip is not None:
            self._take(robot.latest_sip)

    def close(self) -> None:
        self._remove()

    def on_event(self, ev: Any) -> None:
        e = ev.event
        if isinstance(e, s.LaserScanReceived):
            with self._lock:
                self.scan, self.scan_at = e.scan, self.clock()
        elif isinstance(e, s.PacketReceived):
            if isinstance(e.decoded, Sip):
                self._take(e.decoded)
            elif e.packet.type not in LASER_TYPES:  # six a cycle: the laser view shows them
                from arosctl.render import packet_line

                self._log(f"rx {packet_line(e.decoded)}")
        elif isinstance(e, s.CommandSent) and not e.keepalive:
            from arosctl.protocol.command_view import describe_command
            from arosctl.protocol.packet import Packet

            view = describe_command(Packet(e.wire), handshake=False, simulator=self.robot.is_simulator)
            self._log(f"tx {view.line()}")
        elif isinstance(e, (s.SessionWarning, s.ConnectionLost)):
            self._log(f"!! {getattr(e, 'message', None) or getattr(e, 'reason', '')}")

    def _log(self, line: str) -> None:
        with self._lock:
            self.log.append(time.strftime("%H:%M:%S ") + line)

    def _take(self, sip: Sip) -> None:
        now = self.clock()
        with self._lock:
            old = self.sip
            if old is not None:
                for key in ("x_mm", "y_mm", "th_deg", "vel_mm_s", "rotvel_deg_s", "battery_v", "motors_enabled",
                            "estop", "left_stall", "right_stall", "front_bumper_bits", "rear_bumper_bits"):
                    if getattr(old, key) != getattr(sip, key):
                        self.changed[key] = now
                if old.raw.digin != sip.raw.digin or old.raw.digout != sip.raw.digout:
                    self.changed["io"] = now
            self.sip, self.sip_at = sip, now
            for index, rng in sip.sonar:
                self.sonar[index] = (rng, now)

    # ---- rendering -------------------------------------------------------------------------------

    def render(self, width: int = 80, height: int | None = None) -> RenderableType:
        """The current view, `width` columns wide and, with a `height`, in at most `height - 2` lines: the
        two left are the prompt's line (or teleop's cursor) and one spare (a screen filled to its last
        line scrolls, and the next redraw starts one line off). With a small height the sonar ring is
        drawn compactly, the packet log shows its newest lines, and what still does not fit is cut."""
        budget = None if height is None else max(1, height - 2)
        with self._lock:
            view = self.view
            parts: list[RenderableType] = [self._header(width)]
            if self.teleop_line:
                parts.append(Text(self.teleop_line, style="bold yellow"))
            if view in ("all", "position"):
                parts.append(self._position(width))
            if view == "all":
                parts.append(self._summary())
            if view == "flags":
                parts.append(self._flag_bits(width))
            if view == "bumpers":
                parts.append(self._bumpers())
            if view == "all" and budget is not None:
                full = self._sonar(width, full=False)
                compact = (height is not None and height < 34) or _used(parts, width) + _lines(full, width) > budget
                parts.append(self._sonar_compact() if compact else full)
            elif view in ("all", "sonar"):
                parts.append(self._sonar(width, full=view == "sonar"))
            if view == "laser" or (view == "all" and self.scan is not None):
                parts.append(self._laser(full=view == "laser"))
            if view == "io":
                parts.append(self._io())
            if view == "config":
                parts.append(self._config())
            if view == "log":
                keep = 15 if budget is None else max(1, min(15, budget - _used(parts, width)))
                parts.append(Text("\n".join(list(self.log)[-keep:]) or "(no packets yet)"))
        if view == "map":
            parts.append(self._map(width, budget, parts))
        if budget is None:
            return Group(*parts)
        return _clip(Group(*parts), width, budget)

    def _map(self, width: int, budget: int | None, above: list[RenderableType]) -> RenderableType:
        """The map in the lines the parts above leave."""
        if self.map is None:
            return Text("(no map view)")
        rendered: RenderableType = self.map.render(width, (budget or 22) - _used(above, width))
        return rendered

    def _hl(self, key: str, text: str) -> Text:
        fresh = self.clock() - self.changed.get(key, -1e9) < HIGHLIGHT_S
        return Text(text, style="bold reverse" if fresh else "")

    def _header(self, width: int) -> Text:
        """One line, never wrapped, on every view: first the robot's state (MOTORS OFF, E-STOP,
        STALL L/R, BUMPER front1…, in colour), then the link (`_link_header`) in what is left."""
        from arosctl.ui.robot_state import state_text

        state = state_text(self.sip, self.robot.model)
        if not state.cell_len:
            return self._link_header(width)
        state.append(HEAD_SEP)
        state.append_text(self._link_header(max(1, width - state.cell_len)))
        state.truncate(max(1, width), overflow="ellipsis")
        return state

    def _link_header(self, width: int) -> Text:
        """As the width shrinks, the labels get shorter, then the SIP's age, the zero counters and
        the model go, and the port is elided in the middle."""
        st = self.robot.stats()
        ident = self.robot.identity
        age = self.clock() - self.sip_at if self.sip else float("nan")
        lost = self.robot.lost
        link = Text("link ok", style="green")
        rate = st.sip_rate_hz
        if lost:  # nothing arrives any more: say so, and since when, instead of the last rate
            link = Text(f"LINK LOST {self.robot.lost_for or 0.0:.1f} s ago: {lost}", style="bold red")
            rate = 0.0
        errors, junk = st.checksum_failures, st.junk_bytes
        name = ident.name if ident else "?"
        named = f"{name} ({self.robot.model.subclass})" if ident else "?"
        port = self.robot.link.description
        # The forms, longest first: (name, the SIP's rate and age, the counters).
        forms = [
            (named, f"SIP {rate:4.1f} Hz, age {age:4.2f} s", [f"checksum errors {errors}", f"junk {junk} B"]),
            (named, f"SIP {rate:4.1f} Hz, age {age:4.2f} s", [f"cksum err {errors}", f"junk {junk} B"]),
            (named, f"SIP {rate:4.1f} Hz", [f"cksum err {errors}", f"junk {junk} B"]),
            (named, f"SIP {rate:4.1f} Hz", [x for x, n in ((f"cksum err {errors}", errors), (f"junk {junk} B", junk)) if n]),
            (name, f"SIP {rate:.0f} Hz", [x for x, n in ((f"cksum err {errors}", errors), (f"junk {junk} B", junk)) if n]),
        ]
        for i, (who, sips, counters) in enumerate(forms):
            last = i == len(forms) - 1
            rest = [who, sips, *counters]
            room = width - cell_len(HEAD_SEP.join(rest)) - link.cell_len - 2 * len(HEAD_SEP)
            if room >= min(cell_len(port), PORT_MIN) or (last and room >= 4):
                head = Text(HEAD_SEP.join([rest[0], elide(port, room), *rest[1:]]) + HEAD_SEP)
                break
        else:  # not even that fits: no port, and what is left cut at the end
            head = Text(HEAD_SEP.join(rest) + HEAD_SEP)
        head.append_text(link)
        head.truncate(max(1, width), overflow="ellipsis")
        return head

    def _position(self, width: int) -> Table:
        sip = self.sip
        t = Table(show_header=True, header_style="bold", box=None, expand=False, padding=(0, 1))
        # The pose is odometry's (the map view's is the map's): the row says which, and a
        # simulator's true pose has a row of its own beneath.
        true = getattr(self.robot, "true_pose", None)
        t.add_column("", justify="left")
        for col in ("x mm", "y mm", "th °", "vel mm/s", "rot °/s", "battery"):
            t.add_column(col, justify="right")
        if sip is None:
            t.add_row("odometry", *(["-"] * 6))
            return t
        pose = self.robot.pose
        x = pose.x_mm if pose else sip.x_mm
        y = pose.y_mm if pose else sip.y_mm
        battery = f"{sip.battery_real_v:.1f} V" + (f" {sip.state_of_charge_pct}%" if sip.state_of_charge_pct else "")
        t.add_row("odometry", self._hl("x_mm", f"{x:.0f}"), self._hl("y_mm", f"{y:.0f}"),
                  self._hl("th_deg", f"{sip.th_deg:.1f}"),
                  self._hl("vel_mm_s", f"{sip.vel_mm_s:.0f}"), self._hl("rotvel_deg_s", f"{sip.rotvel_deg_s:.1f}"),
                  self._hl("battery_v", battery))
        if true is not None:
            t.add_row("true", f"{true.x_mm:.0f}", f"{true.y_mm:.0f}", f"{true.th_deg:.1f}", "", "", "")
        return t

    def _summary(self) -> Text:
        """The all view's line of flags: motors, e-stop, stalls, bumpers, sonar arrays."""
        sip = self.sip
        if sip is None:
            return Text("")
        out = Text()
        out.append_text(self._hl("motors_enabled", "MOTORS ON " if sip.motors_enabled else "motors off "))
        out.append("E-STOP " if sip.estop else "", style="bold red")
        stall = "".join(x for x, on in (("L", sip.left_stall), ("R", sip.right_stall)) if on)
        out.append_text(self._hl("left_stall", f"stall {stall} " if stall else "no stall "))
        out.append_text(self._hl("front_bumper_bits", f"bumpers front {sip.front_bumper_bits:07b} "))
        out.append_text(self._hl("rear_bumper_bits", f"rear {sip.rear_bumper_bits:07b} "))
        out.append(f"sonar arrays {sip.sonar_arrays:04b}")
        return out

    def _flag_bits(self, width: int) -> RenderableType:
        """The flags view: the SIP's FLAGS word bit by bit, the wheels' stall bits, and the fault
        flags (and FLAGS3) when the firmware sends them (PROTOCOL.md §7.2)."""
        sip = self.sip
        if sip is None:
            return Text("(no SIP yet)")
        raw = sip.raw
        flags = raw.flags

        def bit(mask: int) -> bool:
            return bool(flags & mask)

        arrays = " ".join(str(n + 1) for n in range(4) if sip.sonar_arrays >> n & 1) or "none"
        cells: list[tuple[str, Text]] = [
            ("motors (bit 0)", self._hl("motors_enabled", "ON" if sip.motors_enabled else "off")),
            ("sonar arrays (1-4)", Text(arrays)),
            ("e-stop pressed (5)", Text("YES", style="bold red") if sip.estop else self._hl("estop", "no")),
            ("e-stall engaged (6)", _yes_no(bit(FLAG_ESTALL))),
            ("far ledge IR (7)", _yes_no(bit(FLAG_FAR_LEDGE))),
            ("near ledge IR (8)", _yes_no(bit(FLAG_NEAR_LEDGE))),
            ("joystick button (9)", _yes_no(bit(FLAG_JOY_BUTTON))),
            ("charger power (10)", _yes_no(sip.charger_power_good)),
            ("left wheel stall", self._hl("left_stall", "STALL" if sip.left_stall else "no")),
            ("right wheel stall", self._hl("right_stall", "STALL" if sip.right_stall else "no")),
        ]
        if raw.fault_flags is not None:
            cells.append(("fault flags", Text(f"0x{raw.fault_flags:04X}" if raw.fault_flags else "none",
                                              style="bold red" if raw.fault_flags else "")))
        if raw.flags3 is not None:
            cells.append(("flags3", Text(f"0x{raw.flags3:08X}")))
        per_row = 3 if width >= 100 else 2 if width >= 60 else 1
        t = Table(box=None, show_header=False, padding=(0, 1))
        for _ in range(per_row):
            t.add_column(justify="left")
            t.add_column(justify="left")
        rows = math.ceil(len(cells) / per_row)
        for r in range(rows):
            row: list[Any] = []
            for c in range(per_row):
                k = c * rows + r
                row.extend(cells[k] if k < len(cells) else ("", ""))
            t.add_row(*row)
        return Group(Text(f"FLAGS 0x{flags:04X}  stall and bumpers 0x{raw.stall_bumpers:04X}"), t)

    def _bumpers(self) -> RenderableType:
        """The bumpers view: each of the model's bumper segments (from its parameter file), the ones
        pressed highlighted, and the wheels' stall bits (the same SIP word)."""
        sip = self.sip
        model = self.robot.model
        if sip is None:
            return Text("(no SIP yet)")
        sides = [("front", model.num_front_bumpers if model.front_bumpers else 0, sip.front_bumper_bits,
                  "front_bumper_bits"),
                 ("rear", model.num_rear_bumpers if model.rear_bumpers else 0, sip.rear_bumper_bits,
                  "rear_bumper_bits")]
        stalls = Text("wheels: ")
        stalls.append_text(self._hl("left_stall", "LEFT STALL" if sip.left_stall else "left ok"))
        stalls.append("  ")
        stalls.append_text(self._hl("right_stall", "RIGHT STALL" if sip.right_stall else "right ok"))
        if not any(n for _side, n, _bits, _key in sides):
            note = Text(f"(no bumpers: the {model.subclass} has none in its parameter file")
            if sip.front_bumper_bits or sip.rear_bumper_bits:  # yet the firmware reports some: show them
                note.append(f"; the SIP's bumper bits: front {sip.front_bumper_bits:07b}, "
                            f"rear {sip.rear_bumper_bits:07b}")
            note.append(")")
            return Group(note, stalls)
        t = Table(box=None, show_header=True, header_style="bold", padding=(0, 1))
        for col in ("bumper", "segments", "pressed"):
            t.add_column(col)
        for side, n, bits, key in sides:
            if not n:
                t.add_row(side, "(none)", "-")
                continue
            segs = Text()
            for i in range(n):
                on = bool(bits >> i & 1)
                segs.append(str(i + 1), style="bold red reverse" if on else "")
                segs.append(" ")
            pressed = [str(i + 1) for i in range(7) if bits >> i & 1]
            t.add_row(side, segs, self._hl(key, " ".join(pressed) or "-"))
        return Group(t, stalls)

    def _sonar(self, width: int, full: bool) -> RenderableType:
        model = self.robot.model
        n = model.sonar_num
        if n == 0:
            return Text("(no sonar)")
        now = self.clock()
        cells = []
        closest = min(self.sonar.items(), key=lambda kv: kv[1][0], default=None)
        for i in range(n):
            pose = model.sonar_pose(i)
            angle = f"{pose.heading_deg:+.0f}°" if pose else "?"
            if i in self.sonar:
                rng, at = self.sonar[i]
                style = "bold red" if closest and closest[0] == i else ""
                cells.append((str(i), angle, Text(f"{rng}", style=style), f"{now - at:.1f}"))
            else:
                cells.append((str(i), angle, Text("-"), "-"))
        per_col = 4 if width >= 100 else 2 if width >= 60 else 1
        rows = math.ceil(n / per_col)
        t = Table(box=None, padding=(0, 1), show_header=True, header_style="bold")
        for _ in range(per_col):
            for col, just in (("#", "right"), ("angle", "right"), ("mm", "right"), ("age s", "right")):
                t.add_column(col, justify=just)  # type: ignore[arg-type]
        for r in range(rows):
            row: list[Any] = []
            for c in range(per_col):
                k = c * rows + r
                row.extend(cells[k] if k < n else ("", "", "", ""))
            t.add_row(*row)
        return t

    def _sonar_compact(self) -> Text:
        """One wrapped line of `index:range` for every transducer, the closest highlighted."""
        if self.robot.model.sonar_num == 0:
            return Text("(no sonar)")
        closest = min(self.sonar.items(), key=lambda kv: kv[1][0], default=None)
        out = Text("sonar ")
        for i in range(self.robot.model.sonar_num):
            rng = self.sonar.get(i, (None, 0.0))[0]
            style = "bold red" if closest and closest[0] == i else ""
            out.append(f"{i}:{'-' if rng is None else rng} ", style=style)
        return out

    def _laser(self, full: bool) -> RenderableType:
        scan = self.scan
        if scan is None:
            return Text(no_scan_hint(self.robot))
        if not full:
            from arosctl.render import laser_line

            return Text(laser_line(scan))
        sectors = scan.sectors()
        nearest = min((x for x in sectors if x.min_mm is not None), key=lambda x: x.min_mm or 0, default=None)
        title = Text(f"laser: {len(scan.ranges_mm)} readings, {self.clock() - self.scan_at:.1f} s old")
        t = Table(box=None, padding=(0, 1), show_header=True, header_style="bold")  # (a title would wrap at its width)
        for col in ("sector °", "nearest mm", "at °"):
            t.add_column(col, justify="right")
        for x in reversed(sectors):  # left of the robot first, as on a map seen from above
            style = "bold red" if x is nearest else ""
            t.add_row(f"{x.from_deg:+.0f}…{x.to_deg:+.0f}", Text("-" if x.min_mm is None else str(x.min_mm), style=style),
                      "-" if x.bearing_deg is None else f"{x.bearing_deg:+.0f}")
        return Group(title, t)

    def _io(self) -> Text:
        sip = self.sip
        if sip is None:
            return Text("")
        raw = sip.raw
        return self._hl("io", f"digin {raw.digin if raw.digin is None else f'{raw.digin:08b}'}  "
                              f"digout {raw.digout if raw.digout is None else f'{raw.digout:08b}'}  "
                              f"analog port {raw.anport} = {raw.analog}")

    def _config(self) -> RenderableType:
        cfg = self.robot.config
        if cfg is None:
            return Text("(no CONFIG packet)")
        t = Table(box=None, show_header=False, padding=(0, 1))
        data = cfg.to_json()
        items = [(k, v) for k, v in data.items() if k != "type"]
        half = math.ceil(len(items) / 2)
        for (k1, v1), right in zip(items[:half], [*items[half:], ("", "")], strict=False):
            t.add_row(k1, str(v1), right[0], str(right[1]))
        return t


def no_scan_hint(robot: Any) -> str:
    """Why there is no laser scan, and what would start one where something would."""
    from arosctl.protocol.laser_mounts import laser_mount

    model = robot.model.subclass
    if laser_mount(model) is None:
        return f"(no laser: the {model} has none in its parameter file)"
    if robot.is_simulator:
        return "(no laser scan: a simulator's laser starts with 'send SIM_LRF_ENABLE 2')"
    return "(no laser scan: a real robot's laser is on a port of its own; this view shows a simulator's)"


def elide(text: str, room: int) -> str:
    """`text` in at most `room` cells, its middle left out (…) if it is longer."""
    if cell_len(text) <= room:
        return text
    if room <= 1:
        return "…"[:max(0, room)]
    head = room // 2
    tail = room - 1 - head
    return text[:head] + "…" + (text[-tail:] if tail else "")


def _yes_no(on: bool) -> Text:
    return Text("YES", style="bold") if on else Text("no")


def _used(parts: list[RenderableType], width: int) -> int:
    return sum(_lines(p, width) for p in parts)


def _clip(part: RenderableType, width: int, budget: int) -> RenderableType:
    """`part` in at most `budget` lines: when it takes more, its last line says how many were cut."""
    import io

    from rich.console import Console

    console = Console(file=io.StringIO(), width=max(20, width), force_terminal=True, legacy_windows=False)
    lines = console.render_lines(part, console.options, pad=False)
    if len(lines) <= budget:
        return part
    cut = len(lines) - budget + 1
    kept = lines[:budget - 1]
    segments: list[Segment] = []
    for line in kept:
        segments.extend(line)
        segments.append(Segment.line())
    more = Text(f"… {cut} more line{'s' if cut != 1 else ''} (a taller terminal shows them)",
                style="dim")
    more.truncate(max(20, width), overflow="ellipsis")
    return Group(Segments(segments), more)


def _lines(part: RenderableType, width: int) -> int:
    """How many terminal lines `part` takes at `width` columns (rich wraps at word boundaries)."""
    import io

    from rich.console import Console

    console = Console(file=io.StringIO(), width=max(20, width), force_terminal=True, legacy_windows=False)
    return len(console.render_lines(part, console.options, pad=False))
