"""The error hierarchy shared by every layer.

h11 splits its errors into ours and the peer's. Only ours is raised here: `LocalProtocolError`
is *our* side asking for something the protocol cannot express (a bad command name, an argument
out of range, a command before the session is open). What the peer sends that we cannot make
sense of is never raised: the parser counts it and hunts for the next packet, as on the wire, so
there is no class for it. Every error carries a one-line message and an optional hint that the
command-line tool prints beneath it.
"""

from __future__ import annotations


class ArosError(Exception):
    """Base of every error arosctl raises on purpose."""

    def __init__(self, message: str, hint: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.hint = hint

    def __str__(self) -> str:
        return self.message


class UsageError(ArosError):
    """The caller asked for something invalid (a bad option, argument or value); nothing was sent."""


class LocalProtocolError(ArosError):
    """We were asked to build something the protocol does not allow; nothing was built."""


class BadArgument(LocalProtocolError, UsageError):
    """A command name, argument kind or value is not valid for that command."""


class UnknownCommand(BadArgument):
    """No command of that name or number exists in the command table."""

    def __init__(self, message: str, suggestions: tuple[str, ...] = ()) -> None:
        hint = f"did you mean: {', '.join(suggestions)}?" if suggestions else "see `arosctl send --list`"
        super().__init__(message, hint)
        self.suggestions = suggestions


class UnknownModel(BadArgument):
    """No robot model of that name is in the model table."""

