"""SAY tunes: (duration, tone) pairs in firmware units (PROTOCOL.md §6.3).

Duration bytes count 20 ms steps (1–255, i.e. 20–5100 ms). Tone bytes on ARCOS: 0 = rest,
1–127 = MIDI note number (middle C4 = 60 — the vendor wiki says 64 in one place; standard MIDI
is 60), 128–255 = (tone − 127) × 32 Hz. Older AROS/P2OS/PSOS controllers read the tone byte as
a half-period instead: note names assume ARCOS, raw tone numbers are sent as given.

Words accepted by `parse_tune`: `DURATION_MS:TONE` (raw tone byte, e.g. `200:60`) or
`NOTE:DURATION_MS` (`C5:200`, `F#4:100`, `Bb3:400`, `rest:100`).
"""

from __future__ import annotations

import math
import re

from arosctl.protocol.command_table import SAY_MAX_PAIRS
from arosctl.protocol.commands import encode
from arosctl.protocol.errors import BadArgument

STEP_MS = 20
MAX_DURATION_MS = 255 * STEP_MS
_NOTE = re.compile(r"^(?P<name>[A-Ga-g])(?P<accidental>#|b|s)?(?P<octave>-?\d)$")
_SEMITONE = {"c": 0, "d": 2, "e": 4, "f": 5, "g": 7, "a": 9, "b": 11}

Pair = tuple[int, int]  # (duration in 20 ms steps, tone byte)

TUNES: dict[str, str] = {
    "connect": "C5:100 E5:100",  # what robots play on OPEN: two ascending tones
    "disconnect": "E5:100 D5:100 C5:100",
    "scale": "C4:200 D4:200 E4:200 F4:200 G4:200 A4:200 B4:200 C5:400",
    "alarm": " ".join(["A5:100 rest:100"] * 5),
    "charge": "G4:120 C5:120 E5:120 G5:240 E5:120 G5:480",
}


def note_to_midi(text: str) -> int:
    m = _NOTE.match(text)
    if not m:
        raise BadArgument(f"not a note name: {text!r}", "use e.g. C4, F#5, Bb3 or rest")
    semitone = _SEMITONE[m.group("name").lower()] + {"#": 1, "s": 1, "b": -1, None: 0}[m.group("accidental")]
    midi = 12 * (int(m.group("octave")) + 1) + semitone
    if not 1 <= midi <= 127:
        raise BadArgument(f"note {text} is outside MIDI 1…127")
    return midi


def duration_steps(ms: float) -> int:
    """Milliseconds → 20 ms steps (rounded), validated to the firmware's 1…255."""
    if not math.isfinite(ms):
        raise BadArgument(f"duration {ms:g} ms is not a number of milliseconds",
                          f"give {STEP_MS}…{MAX_DURATION_MS} ms, e.g. C5:200")
    steps = round(ms / STEP_MS)
    if not 1 <= steps <= 255:
        raise BadArgument(f"duration {ms:g} ms is outside {STEP_MS}…{MAX_DURATION_MS} ms (20 ms steps)")
    return steps


def _number(text: str, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise BadArgument(f"bad {what} {text!r} in a tone") from None


def _duration(text: str, word: str) -> int:
    ms = _number(text, "duration")
    if not math.isfinite(ms):
        raise BadArgument(f"bad tone {word!r}: the duration {text} is not a number of milliseconds",
                          f"give {STEP_MS}…{MAX_DURATION_MS} ms, e.g. C5:200")
    return duration_steps(ms)


def parse_word(word: str) -> Pair:
    if ":" not in word:
        raise BadArgument(f"bad tone {word!r}", "use DURATION_MS:TONE (200:60) or NOTE:DURATION_MS (C5:200)")
    left, right = word.split(":", 1)
    if left.lower() in ("rest", "r", "-"):
        return _duration(right, word), 0
    if left[:1].isalpha():
        return _duration(right, word), note_to_midi(left)
    if right[:1].isalpha() and right.lower() not in ("rest", "r"):  # 200:C5, the two forms crossed
        raise BadArgument(f"bad tone {word!r}: a note name goes first ({right}:{left}), a duration first only "
                          "before a raw tone byte (200:60)", "use NOTE:DURATION_MS (C5:200) or DURATION_MS:TONE (200:60)")
    tone = _number(right, "tone")
    if not math.isfinite(tone) or tone != int(tone) or not 0 <= tone <= 255:
        raise BadArgument(f"tone {right} is not a byte 0…255")
    return _duration(left, word), int(tone)


def parse_tune(words: list[str]) -> list[Pair]:
    pairs = [parse_word(w) for word in words for w in word.replace(",", " ").split()]
    if not pairs:
        raise BadArgument("no tones given", f"e.g. C5:200 E5:200, or --tune one of {', '.join(TUNES)}")
    return pairs


def tune_named(name: str) -> list[Pair]:
    if name not in TUNES:
        raise BadArgument(f"unknown tune {name!r}", f"built-in tunes: {', '.join(TUNES)}")
    return parse_tune([TUNES[name]])


def say_packets(pairs: list[Pair]) -> list[tuple[bytes, float]]:
    """SAY packets of at most 20 pairs each, with how long each one plays (seconds)."""
    out = []
    for i in range(0, len(pairs), SAY_MAX_PAIRS):
        chunk = pairs[i : i + SAY_MAX_PAIRS]
        data = bytes(b for pair in chunk for b in pair)
        out.append((encode("SAY", data), sum(d for d, _ in chunk) * STEP_MS / 1000.0))
    return out
