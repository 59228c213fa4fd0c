"""A fault-injecting wrapper around any link, for resilience tests and benchmarks.

Both directions can suffer bit errors at a given rate, dropped and duplicated bytes, delays
(each chunk held back) and stalls (nothing passes for a while); `disconnect()` cuts the link as
an unplugged cable would: nothing more arrives or leaves, and the next read reports the link
closed. Faults are drawn from a seeded generator so a failing run can be repeated.
"""

from __future__ import annotations

import random
import threading
import time
from dataclasses import dataclass

from arosctl.links.base import Link, LinkClosed


@dataclass
class Faults:
    bit_error_rate: float = 0.0
    drop_rate: float = 0.0  # per byte
    duplicate_rate: float = 0.0  # per byte
    delay_s: float = 0.0  # every chunk read is held back this long
    stall_every_s: float = 0.0  # 0: never
    stall_for_s: float = 0.0
    seed: int = 0


@dataclass
class FaultStats:
    bits_flipped: int = 0
    bytes_dropped: int = 0
    bytes_duplicated: int = 0
    stalls: int = 0


class FaultyLink:
    def __init__(self, inner: Link, faults: Faults, *, affect_writes: bool = True) -> None:
        self.inner = inner
        self.faults = faults
        self.affect_writes = affect_writes
        self.description = f"{inner.description} (with faults)"
        self.target = inner.target
        self.baud_matters = inner.baud_matters
        self.no_sync_hint = inner.no_sync_hint
        self.stats = FaultStats()
        # One generator per direction, so what reads suffer does not depend on when writes happen.
        self._rng_in = random.Random(faults.seed)
        self._rng_out = random.Random(faults.seed + 1)
        self._lock = threading.Lock()
        self._cut = False
        self._start = time.monotonic()

    def disconnect(self) -> None:
        self._cut = True

    def _mangle(self, data: bytes, rng: random.Random) -> bytes:
        f, st = self.faults, self.stats
        if not (f.bit_error_rate or f.drop_rate or f.duplicate_rate):
            return data
        out = bytearray()
        with self._lock:
            for b in data:
                if f.drop_rate and rng.random() < f.drop_rate:
                    st.bytes_dropped += 1
                    continue
                if f.bit_error_rate:
                    # The number of flipped bits in 8 is rare enough to draw per bit only when due.
                    for bit in range(8):
                        if rng.random() < f.bit_error_rate:
                            b ^= 1 << bit
                            st.bits_flipped += 1
                out.append(b)
                if f.duplicate_rate and rng.random() < f.duplicate_rate:
                    out.append(b)
                    st.bytes_duplicated += 1
        return bytes(out)

    def _stalled(self) -> bool:
        f = self.faults
        if not f.stall_every_s:
            return False
        phase = (time.monotonic() - self._start) % (f.stall_every_s + f.stall_for_s)
        return phase >= f.stall_every_s

    def read(self, max_bytes: int, timeout: float) -> bytes:
        if self._cut:
            time.sleep(min(timeout, 0.05))
            raise LinkClosed("link cut (fault injection)")
        if self._stalled():
            self.stats.stalls += 1
            time.sleep(min(timeout, 0.05))
            return b""
        data = self.inner.read(max_bytes, timeout)
        if data and self.faults.delay_s:
            time.sleep(self.faults.delay_s)
        return self._mangle(data, self._rng_in) if data else data

    def cancel_read(self) -> None:
        cancel = getattr(self.inner, "cancel_read", None)
        if cancel is not None:
            cancel()

    def write(self, data: bytes) -> None:
        if self._cut:
            return  # into the void, as on a cut cable
        self.inner.write(self._mangle(data, self._rng_out) if self.affect_writes else data)

    def discard_input(self) -> None:
        self.inner.discard_input()

    def set_baud(self, baud: int) -> None:
        self.inner.set_baud(baud)

    def close(self) -> None:
        self.inner.close()
