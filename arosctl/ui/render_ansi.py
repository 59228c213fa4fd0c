"""Render a rich renderable to ANSI text, for prompt-toolkit to draw (nothing is printed)."""

from __future__ import annotations

import io
from typing import Any


def render_ansi(renderable: Any, width: int, color: bool = True) -> str:
    from rich.console import Console

    buf = io.StringIO()
    console = Console(file=buf, width=max(20, width), force_terminal=color, color_system="standard" if color else None,
                      legacy_windows=False, highlight=False, soft_wrap=False)
    console.print(renderable, end="")
    return buf.getvalue()
