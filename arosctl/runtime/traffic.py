"""Watching traffic live: a proxy between a client and the robot, or a passive tap on one or two
ports. Reader threads put what they see on one queue, in the order it crossed the wire;
`records()` reads it as `Record`s (for `io.records.capture_events`) until a side ends or the
time is up. `close()` stops the threads and closes every link.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Iterator

from arosctl.io.records import Record
from arosctl.links.base import Link, LinkClosed


class LiveTraffic:
    def __init__(self) -> None:
        self._chunks: queue.Queue[Record | None] = queue.Queue()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._links: list[Link] = []

    def records(self, duration: float | None = None) -> Iterator[Record]:
        end = None if duration is None else time.monotonic() + duration
        while True:
            timeout = 0.2 if end is None else max(0.0, min(0.2, end - time.monotonic()))
            try:
                item = self._chunks.get(timeout=timeout)
            except queue.Empty:
                if end is not None and time.monotonic() >= end:
                    return
                continue
            if item is None:
                return
            yield item

    def _start(self, name: str, target: object, *args: object) -> None:
        th = threading.Thread(target=target, args=args, name=f"arosctl-sniff-{name}", daemon=True)  # type: ignore[arg-type]
        self._threads.append(th)
        th.start()

    def close(self) -> None:
        self._stop.set()
        for th in self._threads:
            th.join(timeout=2)
        for link in self._links:
            link.close()

    def __enter__(self) -> LiveTraffic:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def proxy(client: Link, robot: Link) -> LiveTraffic:
    """Relay `client` <-> `robot` byte for byte, untouched, recording both directions."""
    live = LiveTraffic()
    live._links = [robot, client]
    chunks, stop = live._chunks, live._stop

    def client_to_robot() -> None:
        try:
            while not stop.is_set():
                data = client.read(65536, 0.1)
                if data:
                    chunks.put(Record(time.time(), "tx", data))  # queued first: a reply must not overtake it
                    robot.write(data)
        except (OSError, LinkClosed):
            pass
        finally:
            stop.set()
            chunks.put(None)

    def robot_to_client() -> None:
        try:
            while not stop.is_set():
                data = robot.read(65536, 0.1)
                if data:
                    chunks.put(Record(time.time(), "rx", data))
                    client.write(data)
        except (OSError, LinkClosed):
            pass
        finally:
            stop.set()
            chunks.put(None)

    live._start("client_to_robot", client_to_robot)
    live._start("robot_to_client", robot_to_client)
    return live


def tap(links: list[tuple[str, Link]]) -> LiveTraffic:
    """Only listen: each (direction, link) is read and recorded as that direction; nothing is sent."""
    live = LiveTraffic()
    live._links = [link for _side, link in links]
    chunks, stop = live._chunks, live._stop

    def reader(side: str, link: Link) -> None:
        try:
            while not stop.is_set():
                data = link.read(65536, 0.1)
                if data:
                    chunks.put(Record(time.time(), side, data))
        except LinkClosed:
            chunks.put(None)

    for side, link in links:
        live._start(side, reader, side, link)
    return live
