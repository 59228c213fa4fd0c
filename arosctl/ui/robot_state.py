"""The robot's state in a few coloured words, for the header line of every view (the dashboard,
teleop, `status --watch` on a terminal): MOTORS OFF, E-STOP, STALL L/R, BUMPER front1… — what
stops a robot from doing what it is asked, which the numbers below would not say."""

from __future__ import annotations

from typing import TYPE_CHECKING

from rich.text import Text

from arosctl.runtime.motion import bumper_names

if TYPE_CHECKING:
    from arosctl.protocol.models import RobotModel
    from arosctl.protocol.sip import Sip

ALARM = "bold white on red"
WARN = "bold black on yellow"
OK = "green"


def state_words(sip: Sip, model: RobotModel) -> list[tuple[str, str]]:
    """(word, style) for each thing wrong, in the order they matter; `motors on` when nothing is."""
    words: list[tuple[str, str]] = []
    if sip.estop:
        words.append(("E-STOP", ALARM))
    if not sip.motors_enabled:
        words.append(("MOTORS OFF", WARN))
    stalled = "".join(side for side, on in (("L", sip.left_stall), ("R", sip.right_stall)) if on)
    if stalled:
        words.append((f"STALL {'/'.join(stalled)}", ALARM))
    pressed = sorted(bumper_names(sip, model))
    if pressed:
        words.append((f"BUMPER {' '.join(pressed)}", ALARM))
    return words or [("motors on", OK)]


def state_text(sip: Sip | None, model: RobotModel) -> Text:
    """The words as one coloured line; empty before the first SIP."""
    out = Text()
    if sip is None:
        return out
    for i, (word, style) in enumerate(state_words(sip, model)):
        if i:
            out.append(" ")
        out.append(word, style=style)
    return out
