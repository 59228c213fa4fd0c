"""The Pioneer / AROS / P2OS / ARCOS wire protocol, with no I/O in it.

Bytes in, typed packets out, and the other way: framing and checksum (`packet`), the command
table and encoder (`command_table`, `commands`), robot packet decoders (`sip`, `config_packet`,
`session_packets`, `server_packets`, `decode`), robot models (`models`), odometry (`odometry`), the client
session state machine (`session`) and the answering side's (`server_session`: the simulator's
firmware and `serve` answer a client's handshake with it). Nothing here touches a serial port, a socket, a thread or the
clock: callers pass bytes and the current time in.

Layer rule: the bottom layer. Imports nothing of arosctl outside this package and no I/O, clock
or thread module (tests/test_protocol_purity.py reads every import). Owns every protocol fact:
framing, the command table, packet layouts, models, odometry, and the sessions' state — a
phase changes only inside `ClientSession` or `ServerSession`, and the safe-close sequence is
`safe_close_packets`.
"""
