"""Register `sim://` with pyserial, so the built-in simulator is just another port."""

from __future__ import annotations


def register() -> None:
    import serial

    if "arosctl.links" not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append("arosctl.links")
