"""The shell's history file: where it is (`AROSCTL_HISTORY`, else the XDG state directory), made
0600 as bash makes its own, and one warning line when it cannot be kept.

A history that cannot be read or written (the path is a directory, its parent a file, no
permission, a full disk) never stops the shell nor prints a traceback at its prompt: the shell
says so once on stderr and goes on with a history kept in memory. Imported only by the
interactive shell (prompt-toolkit is loaded with it).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from pathlib import Path

from prompt_toolkit.history import FileHistory, History, InMemoryHistory

HISTORY_MODE = 0o600  # the commands typed at a robot are the user's own business


def history_path() -> Path:
    explicit = os.environ.get("AROSCTL_HISTORY")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"), ".local", "state")
    return Path(base) / "arosctl" / "history"


def open_history(warn: Callable[[str], None]) -> History:
    """The history at `history_path()`, created 0600 if new; if it cannot be used, `warn` is told
    once and an in-memory history is returned."""
    path = history_path()
    try:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except FileExistsError:  # mkdir's word for a parent that is a file: [Errno 17] misleads
            raise NotADirectoryError(20, os.strerror(20)) from None
        os.close(os.open(path, os.O_RDONLY | os.O_CREAT, HISTORY_MODE))
        if not os.access(path, os.R_OK | os.W_OK):
            raise PermissionError(13, "not readable and writable")
    except OSError as exc:
        warn(_unusable(path, exc))
        return InMemoryHistory()
    return _GuardedFileHistory(str(path), warn)


def _unusable(path: Path, exc: OSError) -> str:
    why = exc.strerror or str(exc)
    return f"arosctl: warning: shell history off: cannot use {path}: {why}"


class _GuardedFileHistory(FileHistory):
    """A file history whose read or write failing later (a full disk) is one warning, not a
    traceback under the prompt: from then on it keeps what is typed in memory only."""

    def __init__(self, filename: str, warn: Callable[[str], None]) -> None:
        super().__init__(filename)
        self._warn: Callable[[str], None] | None = warn

    def _failed(self, exc: OSError) -> None:
        if self._warn is not None:
            self._warn(_unusable(Path(str(self.filename)), exc))
            self._warn = None

    def load_history_strings(self) -> Iterable[str]:
        try:
            return list(super().load_history_strings())
        except OSError as exc:
            self._failed(exc)
            return []

    def store_string(self, string: str) -> None:
        if self._warn is None:
            return
        try:
            super().store_string(string)
        except OSError as exc:
            self._failed(exc)
