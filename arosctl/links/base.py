"""The one interface every transport offers to the runtime."""

from __future__ import annotations

from typing import Protocol


class Link(Protocol):
    """A byte pipe to a robot. `read` returns b"" on timeout and raises `LinkClosed` at EOF."""

    kind: str  # "serial", "tcp", "sim", "url"
    description: str  # what was opened, for messages and `--json` output

    def read(self, max_bytes: int, timeout: float) -> bytes: ...

    def write(self, data: bytes) -> None: ...

    def close(self) -> None: ...

    def discard_input(self) -> None: ...

    def set_baud(self, baud: int) -> None: ...


class LinkClosed(Exception):
    """The other end closed the link (EOF, socket closed, device unplugged)."""
