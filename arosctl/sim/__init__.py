"""The built-in simulator: firmware emulation (`firmware`), motion (`physics`), maps and sonar
(`world`), and the ways to reach it (`server`: TCP and pty; `arosctl.links.protocol_sim`: sim://).

Layer rule: beside `links` (the in-process sim:// link embeds it; its server uses `links`). Imports
`protocol`, `links` and `arosctl.errors`; never `runtime`, `ui` or `cli`. Builds its packets
with the same layouts the decoders read, so the two cannot disagree.
"""
