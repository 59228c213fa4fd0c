"""The built-in simulator: firmware emulation (`firmware`), motion (`physics`), maps and sonar
(`world`), and the ways to reach it (`server`: TCP and pty; `protocol_sim`: the sim:// pyserial
URL handler, which the runtime puts on pyserial's search path).

Layer rule: above `links` (its server accepts clients through `links.listen`), below `runtime`.
Imports `protocol`, `links` and `arosctl.errors`; never `runtime`, `ui` or `cli`, and `links`
never imports it. Builds its packets with the same layouts the decoders read, so the two
cannot disagree.
"""
