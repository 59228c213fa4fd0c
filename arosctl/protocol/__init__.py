"""The Pioneer / AROS / P2OS / ARCOS wire protocol, with no I/O in it.

Bytes in, typed packets out, and the other way: framing and checksum (`packet`), the command
table and encoder (`command_table`, `commands`), robot packet decoders (`sip`, `config_packet`,
`session_packets`, `server_packets`, `decode`), robot models (`models`), odometry (`odometry`) and the client
session state machine (`session`). Nothing here touches a serial port, a socket, a thread or the
clock: callers pass bytes and the current time in.
"""
