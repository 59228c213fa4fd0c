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
KEYS = {"port", "baud", "model", "timeout", "capture"} | LIMIT_KEYS


def config_path() -> Path:
    explicit = os.environ.get("AROSCTL_CONFIG")
    if explicit:
        return Path(explicit)
    from typer import get_app_dir

    return Path(get_app_dir("arosctl")) / "config.toml"


def load_settings(profile: str | None) -> dict[str, Any]:
    """The values [defaults] and the profile give, merged (profile wins)."""
    path = config_path()
    if not path.is_file():
        if profile:
            raise BadArgument(f"no profile {profile!r}: there is no config file at {path}",
                              "create it with a [profiles.NAME] table (see the README)")
        return {}
    import tomllib  # only when there is a config file

    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise BadFile(f"cannot read config {path}: {exc}") from None
    merged: dict[str, Any] = {}
    for section, where in ((data.get("defaults", {}), "[defaults]"),
                           (data.get("profiles", {}).get(profile, {}) if profile else {}, f"[profiles.{profile}]")):
        if not isinstance(section, dict):
            raise BadFile(f"{path}: {where} must be a table")
        unknown = set(section) - KEYS
        if unknown:
            raise BadFile(f"{path}: {where}: unknown key(s) {', '.join(sorted(unknown))}",
                          f"known keys: {', '.join(sorted(KEYS))}")
        merged.update(section)
    if profile and profile not in data.get("profiles", {}):
        known = ", ".join(sorted(data.get("profiles", {}))) or "none"
        raise BadArgument(f"no profile {profile!r} in {path}", f"profiles there: {known}")
    return merged
