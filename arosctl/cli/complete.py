"""Dynamic completion of values (the shell scripts in completions/ call back into arosctl)."""

from __future__ import annotations


def command_names(incomplete: str) -> list[str]:
    """Command names starting with `incomplete`, in any case (`send` takes `vel` as `VEL`), spelled
    on from what was typed: the shell keeps only candidates that start with the typed word."""
    from arosctl.protocol.command_table import all_names

    names = [n for n in all_names() if n.lower().startswith(incomplete.lower())]
    if incomplete.islower():
        return [n.lower() for n in names]
    return [incomplete + n[len(incomplete):] for n in names]


def model_names(incomplete: str) -> list[str]:
    from arosctl.protocol.models import model_names as names

    return [n for n in names() if n.startswith(incomplete.lower())]


def port_names(incomplete: str) -> list[str]:
    candidates = ["sim://", "localhost:8101"]
    try:
        from serial.tools import list_ports

        candidates += sorted(p.device for p in list_ports.comports())
    except Exception:  # completion must never fail loudly
        pass
    return [c for c in candidates if c.startswith(incomplete)]


def tune_names(incomplete: str) -> list[str]:
    from arosctl.protocol.tones import TUNES

    return [t for t in TUNES if t.startswith(incomplete)]


def view_names(incomplete: str) -> list[str]:
    from arosctl.ui.dashboard import VIEWS

    return [v for v in VIEWS if v.startswith(incomplete)]
