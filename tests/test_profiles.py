"""Connection settings from the config file: profiles, precedence, a broken file."""

from __future__ import annotations

import json
import os
import subprocess

from conftest import arosctl_exe
from peers import ScriptedRobot


def run(*args: str, env: dict | None = None, stdin: str | None = None, timeout: float = 60):
    return subprocess.run([*arosctl_exe(), *args], capture_output=True, text=True, timeout=timeout, input=stdin,
                          env={**os.environ, **(env or {})})


def test_profile_precedence_cli_over_env_over_profile_over_defaults(tmp_path):
    with ScriptedRobot(model="p3at-sh") as peer:
        cfg = tmp_path / "config.toml"
        cfg.write_text(f'[defaults]\nport = "sim://amigo-sh"\n\n[profiles.lab]\nport = "{peer.port}"\n')
        env = {"AROSCTL_CONFIG": str(cfg)}
        env_no_port = {k: v for k, v in os.environ.items() if k != "AROSCTL_PORT"}
        base = {**env_no_port, **env}
        sub = lambda *a, **kw: subprocess.run([*arosctl_exe(), *a], capture_output=True, text=True,  # noqa: E731
                                              timeout=60, env={**base, **kw})
        assert json.loads(sub("sync", "--json").stdout)["subclass"] == "amigo-sh"  # [defaults]
        assert json.loads(sub("sync", "--json", "--profile", "lab").stdout)["subclass"] == "p3at-sh"  # profile
        r = sub("sync", "--json", "--profile", "lab", AROSCTL_PORT="sim://powerbot")  # env beats profile
        assert json.loads(r.stdout)["subclass"] == "powerbot"
        r = sub("sync", "--json", "--profile", "lab", "--port", "sim://p3dx-sh", AROSCTL_PORT="sim://powerbot")
        assert json.loads(r.stdout)["subclass"] == "p3dx-sh"  # the command line beats everything
        r = sub("sync", "--profile", "nosuch")
        assert r.returncode == 2 and "lab" in r.stderr


def test_bad_config_file_is_exit_7(tmp_path):
    cfg = tmp_path / "config.toml"
    cfg.write_text("[defaults\nport=")
    r = run("sync", env={"AROSCTL_CONFIG": str(cfg)})
    assert r.returncode == 7 and "config" in r.stderr
