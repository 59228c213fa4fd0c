"""The optional TOML configuration file with named profiles.

    # ~/.config/arosctl/config.toml  (or $AROSCTL_CONFIG)
    [defaults]
    port = "sim://"

    [profiles.lab]
    port = "/dev/ttyUSB0"
    baud = 9600
    model = "p3dx-sh"
    max_vel = 400      # teleop limits in the shell, mm/s and deg/s
    max_rvel = 45

Precedence: command line > environment (AROSCTL_*) > the chosen profile (--profile or
$AROSCTL_PROFILE) > [defaults] > built-in defaults.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from arosctl.errors import BadArgument, BadFile

LIMIT_KEYS = {"max_vel", "max_rvel"}  # the shell's teleop limits, mm/s and deg/s
# Each key's kind: what the file must hold there (checked on reading, so a mistake names its line's key).
KINDS = {"port": "text", "baud": "baud", "model": "text", "timeout": "number", "capture": "text",
         "max_vel": "number", "max_rvel": "number"}
KEYS = set(KINDS)


def config_path() -> Path:
    explicit = os.environ.get("AROSCTL_CONFIG")
    if explicit:
        return Path(explicit)
    from typer import get_app_dir

    return Path(get_app_dir("arosctl")) / "config.toml"


def config_is_explicit() -> bool:
    """A file named by $AROSCTL_CONFIG must exist; the default one is optional."""
    return bool(os.environ.get("AROSCTL_CONFIG"))


def _shown(value: Any) -> str:
    return f'"{value}"' if isinstance(value, str) else str(value).lower() if isinstance(value, bool) else repr(value)


def _check(path: Path, where: str, key: str, value: Any) -> Any:
    """The value of `key`, or BadFile naming the file, table and key."""
    kind = KINDS[key]
    ok = {"text": isinstance(value, str) and value.strip() != "",
          "number": isinstance(value, int | float) and not isinstance(value, bool),
          "baud": (isinstance(value, int) and not isinstance(value, bool) and value > 0)
          or (isinstance(value, str) and (value.strip().lower() == "auto" or value.strip().isdigit()))}[kind]
    if not ok:
        expected = {"text": "a non-empty string", "number": "a number",
                    "baud": "a baud rate (e.g. 9600) or \"auto\""}[kind]
        raise BadFile(f"{path}: {where} {key}: expected {expected}, got {_shown(value)}",
                      {"text": f'quote it: {key} = "…"'}.get(kind))
    if kind == "number" and value <= 0:
        raise BadFile(f"{path}: {where} {key}: must be positive, got {value}")
    return value


def load_settings(profile: str | None) -> dict[str, Any]:
    """The values [defaults] and the profile give, merged (profile wins), each checked."""
    path = config_path()
    if not path.is_file():
        if config_is_explicit():
            reason = "is not a file" if path.exists() else "does not exist"
            raise BadFile(f"config file {path} {reason} (named by AROSCTL_CONFIG)",
                          "create it, or unset AROSCTL_CONFIG to use the default")
        if profile:
            raise BadArgument(f"no profile {profile!r}: there is no config file at {path}",
                              "create it with a [profiles.NAME] table (see the README)")
        return {}
    import tomllib  # only when there is a config file

    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise BadFile(f"cannot read config {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise BadFile(f"{path}: not a text file (TOML must be UTF-8)") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise BadFile(f"{path}: not valid TOML: {exc}") from None
    profiles = data.get("profiles", {})
    if not isinstance(profiles, dict):
        raise BadFile(f"{path}: profiles must be tables ([profiles.NAME])")
    merged: dict[str, Any] = {}
    for section, where in ((data.get("defaults", {}), "[defaults]"),
                           (profiles.get(profile, {}) if profile else {}, f"[profiles.{profile}]")):
        if not isinstance(section, dict):
            raise BadFile(f"{path}: {where} must be a table")
        unknown = set(section) - KEYS
        if unknown:
            raise BadFile(f"{path}: {where}: unknown key(s) {', '.join(sorted(unknown))}",
                          f"known keys: {', '.join(sorted(KEYS))}")
        merged.update({key: _check(path, where, key, value) for key, value in section.items()})
    if profile and profile not in profiles:
        known = ", ".join(sorted(profiles)) or "none"
        raise BadArgument(f"no profile {profile!r} in {path}", f"profiles there: {known}")
    return merged
