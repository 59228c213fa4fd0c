"""A server's one loop: a selector over its listeners and clients that another thread can wake,
run on the caller's thread (`serve_forever`) or a thread of its own (`start`), and stopped from
anywhere (`stop`), leaving no thread behind. The simulator's server and `serve` are both one.
"""

from __future__ import annotations

import selectors
import socket
import threading
from typing import Any, Self

_WAKE = object()


class SelectorLoop:
    """Subclasses write `serve_forever` (looping `while not self.stopping`, on `ready(timeout)`)
    and `_shutdown` (close what they own; called once the loop is over, maybe twice)."""

    thread_name = "arosctl-loop"

    def __init__(self) -> None:
        self._sel = selectors.DefaultSelector()
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._sel.register(self._wake_r, selectors.EVENT_READ, _WAKE)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # ---- what a subclass's loop uses ---------------------------------------------------------

    def register(self, fileobj: Any, data: Any) -> None:
        self._sel.register(fileobj, selectors.EVENT_READ, data)

    def unregister(self, fileobj: Any) -> None:
        try:
            self._sel.unregister(fileobj)
        except (KeyError, ValueError):
            pass

    def ready(self, timeout: float) -> list[Any]:
        """The data of every registered object that became readable within `timeout` (a wake-up
        only cuts the wait short)."""
        found = []
        for key, _mask in self._sel.select(timeout):
            if key.data is _WAKE:
                try:
                    self._wake_r.recv(64)
                except OSError:
                    pass
            else:
                found.append(key.data)
        return found

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    def wake(self) -> None:
        """Cut the loop's wait short (from any thread)."""
        try:
            self._wake_w.send(b"x")
        except OSError:
            pass

    def close_selector(self) -> None:
        for sock in (self._wake_r, self._wake_w):
            try:
                sock.close()
            except OSError:
                pass
        try:
            self._sel.close()
        except Exception:
            pass

    # ---- running ------------------------------------------------------------------------------

    def serve_forever(self) -> None:
        raise NotImplementedError

    def _shutdown(self) -> None:
        raise NotImplementedError

    def _run_in_thread(self) -> None:
        self.serve_forever()

    def start(self) -> Self:
        """Run the loop in a background thread (tests, in-process use)."""
        self._thread = threading.Thread(target=self._run_in_thread, name=self.thread_name, daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self.wake()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)
        self._shutdown()

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
