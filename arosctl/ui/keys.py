"""The teleop keys as data: one table that teleop's `?`, the shell's man page (`docgen`) and the
README's list are written from, so that they cannot drift apart (`tests/test_docs.py` checks).

Each entry is the key(s) as printed, what they do in a word or two (the `?` line, which must fit
80 columns), and, where the short form leaves something out, the longer words of the man page.
Pure data: importing it costs nothing (no prompt-toolkit).
"""

from __future__ import annotations

from typing import NamedTuple

STEP_VEL_MM_S = 50  # one press of ↑/↓
STEP_RVEL_DEG_S = 10  # one press of ←/→
ROS_SCALE_PCT = 10  # one press of q/z (ROS layout)


class Key(NamedTuple):
    keys: str
    does: str  # the `?` line's words
    more: str = ""  # the man page's, added after `does`


ARROW_LAYOUT: tuple[Key, ...] = (
    Key("↑/↓", f"speed ±{STEP_VEL_MM_S} mm/s", "per press; below zero is reverse"),
    Key("←/→", f"turn ±{STEP_RVEL_DEG_S}°/s", "per press (+ is left)"),
    Key("Space", "E-STOP", "the panic stop: ESTOP (maximum deceleration), the set-points zeroed"),
    Key("e/E", "motors on/off"),
    Key("L", "ROS layout"),
    Key("views", "1-9, 0 (s p b i o f r a m l)",
        "1 all, 2 position, 3 sonar, 4 bumpers, 5 I/O, 6 flags, 7 config, 8 packet log, 9 map, 0 laser; "
        "or the vendor demo's letters"),
    Key("+/-", "zoom", "the map view in or out"),
    Key("?", "keys", "show or hide this list"),
    Key("Ctrl-Z", "E-STOP, suspend (fg: back at 0)", "the panic stop at once, then suspend as at the prompt; "
                                                     "fg: back in teleop at zero speed, latched or not"),
    Key("Esc", "leave", "with the same panic stop (as Ctrl-C and a lost link)"),
)

ROS_LAYOUT: tuple[Key, ...] = (
    Key("ROS", "u i o / j k l / m , .", "forward-left, forward, forward-right / left, stop, right / back-right, "
                                        "back, back-left"),
    Key("k", "stop"),
    Key("q/z", f"speeds ±{ROS_SCALE_PCT}%", "scale the ROS layout's speed and turn rate"),
    Key("Space", "E-STOP", "as in the arrow layout"),
    Key("e/E", "motors"),
    Key("L", "arrows", "back to the arrow layout"),
    Key("views", "1-9, 0 (9 map, 0 laser)"),
    Key("+/-", "zoom"),
    Key("Ctrl-Z", "E-STOP, suspend (fg: back at 0)"),
    Key("Esc", "leave"),
)

GROUP_SEP = "   "


def help_text(ros: bool) -> str:
    """The `?` line: every key of the layout, groups apart by `GROUP_SEP` (teleop breaks lines there)."""
    return GROUP_SEP.join(f"{k.keys}: {k.does}" for k in (ROS_LAYOUT if ros else ARROW_LAYOUT))


def described(key: Key) -> str:
    """A key's meaning in full (the man page)."""
    return f"{key.does}: {key.more}" if key.more else key.does
