"""Robot packet type numbers (PROTOCOL.md §7.1), in one light module every decoder can import."""

from __future__ import annotations

SYNC0_ECHO = 0x00
SYNC1_ECHO = 0x01
SYNC2_REPLY = 0x02
CONFIG_TYPE = 0x20
SIP_TYPES = frozenset(range(0x30, 0x35))
RESET_WITH_DATA = 0xFE
RESET = 0xFF
SIM_LASER, SIM_LASER_EXT, SIMSTAT, SIMINFO = 0x60, 0x61, 0x62, 0x63
SIM_MAP_CHANGED = 0x66
SIMULATOR_ONLY_TYPES = frozenset((SIM_LASER, SIM_LASER_EXT, SIMSTAT, SIMINFO, SIM_MAP_CHANGED))
