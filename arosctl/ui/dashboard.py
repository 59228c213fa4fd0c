"""The live dashboard: rich renderables built from a robot's decoded SIPs.

`Dashboard` listens to a `Robot`, keeps the latest values (and when each changed, so fresh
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

from rich.console import Group, RenderableType
from rich.table import Table
from rich.text import Text

from arosctl.protocol import session as s
from arosctl.protocol.laser_scan import LaserScan
from arosctl.protocol.packet_types import SIM_LASER, SIM_LASER_EXT
from arosctl.protocol.sip import Sip

VIEWS = ("all", "position", "sonar", "laser", "bumpers", "io", "flags", "config", "log", "map")
HIGHLIGHT_S = 0.6
LASER_TYPES = frozenset((SIM_LASER, SIM_LASER_EXT))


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
        """The current view; with a small `height` the sonar ring is drawn compactly."""
        compact = height is not None and height < 34
        with self._lock:
            view = self.view
            parts: list[RenderableType] = [self._header()]
            if self.teleop_line:
                parts.append(Text(self.teleop_line, style="bold yellow"))
            if view in ("all", "position"):
                parts.append(self._position(width))
            if view in ("all", "flags", "bumpers"):
                parts.append(self._flags())
            if view == "all" and compact:
                parts.append(self._sonar_compact())
            elif view in ("all", "sonar"):
                parts.append(self._sonar(width, full=view == "sonar"))
            if view == "laser" or (view == "all" and self.scan is not None):
                parts.append(self._laser(full=view == "laser"))
            if view == "io":
                parts.append(self._io())
            if view == "config":
                parts.append(self._config())
            if view == "log":
                parts.append(Text("\n".join(list(self.log)[-15:]) or "(no packets yet)"))
        if view == "map":
            parts.append(self._map(width, height, parts))
        return Group(*parts)

    def _map(self, width: int, height: int | None, above: list[RenderableType]) -> RenderableType:
        """The map in the rows the lines above leave, less two: the prompt's line and one spare (a screen
        filled to its last line scrolls, and the next redraw starts one line off)."""
        if self.map is None:
            return Text("(no map view)")
        used = sum(_lines(p, width) for p in above)
        rendered: RenderableType = self.map.render(width, (height or 24) - used - 2)
        return rendered

    def _hl(self, key: str, text: str) -> Text:
        fresh = self.clock() - self.changed.get(key, -1e9) < HIGHLIGHT_S
        return Text(text, style="bold reverse" if fresh else "")

    def _header(self) -> Text:
        st = self.robot.stats()
        ident = self.robot.identity
        age = self.clock() - self.sip_at if self.sip else float("nan")
        name = f"{ident.name} ({self.robot.model.subclass})" if ident else "?"
        lost = self.robot.lost
        link = Text("link ok", style="green")
        rate = st.sip_rate_hz
        if lost:  # nothing arrives any more: say so, and since when, instead of the last rate
            link = Text(f"LINK LOST {self.robot.lost_for or 0.0:.1f} s ago: {lost}", style="bold red")
            rate = 0.0
        head = Text(f"{name}  {self.robot.link.description}  SIP {rate:4.1f} Hz, age {age:4.2f} s  "
                    f"checksum errors {st.checksum_failures}  junk {st.junk_bytes} B  ")
        head.append_text(link)
        return head

    def _position(self, width: int) -> Table:
        sip = self.sip
        t = Table(show_header=True, header_style="bold", box=None, expand=False, padding=(0, 1))
        for col in ("x mm", "y mm", "th °", "vel mm/s", "rot °/s", "battery"):
            t.add_column(col, justify="right")
        if sip is None:
            t.add_row(*(["-"] * 6))
            return t
        pose = self.robot.pose
        x = pose.x_mm if pose else sip.x_mm
        y = pose.y_mm if pose else sip.y_mm
        battery = f"{sip.battery_real_v:.1f} V" + (f" {sip.state_of_charge_pct}%" if sip.state_of_charge_pct else "")
        t.add_row(self._hl("x_mm", f"{x:.0f}"), self._hl("y_mm", f"{y:.0f}"), self._hl("th_deg", f"{sip.th_deg:.1f}"),
                  self._hl("vel_mm_s", f"{sip.vel_mm_s:.0f}"), self._hl("rotvel_deg_s", f"{sip.rotvel_deg_s:.1f}"),
                  self._hl("battery_v", battery))
        return t

    def _flags(self) -> Text:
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
            return Text("(no laser scan: a simulator's laser starts with 'send SIM_LRF_ENABLE 2')")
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


def _lines(part: RenderableType, width: int) -> int:
    """How many terminal lines `part` takes at `width` columns (rich wraps at word boundaries)."""
    import io

    from rich.console import Console

    console = Console(file=io.StringIO(), width=max(20, width), force_terminal=True, legacy_windows=False)
    return len(console.render_lines(part, console.options, pad=False))
