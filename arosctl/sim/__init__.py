"""The built-in simulator: firmware emulation (`firmware`), motion (`physics`), maps and sonar
(`world`), and the ways to reach it (`server`: TCP and pty; `arosctl.links.protocol_sim`: sim://)."""
