"""Traffic files: one module per format, and `open_records` to read any of them.

    records    Record (a timed chunk of one direction) and capture_events (chunks -> packets)
    aroslog    the .aroslog capture format: reader and CaptureWriter
    spy        pyserial spy:// hexdump logs (read only)
    raw        raw binary dumps of one direction (read only)
    reader     open_records(path, fmt=None): the format from the name, else from the first bytes

Layer rule: imports `protocol` and `arosctl.errors` only (no links, runtime or CLI); owns
everything about how traffic is laid out in a file. Nothing is imported here, so that a command
pays only for the formats it reads.
"""
