"""The mock's UDP MAVLink link, with loss, delay and drop-outs injected as `Faults` say (only a link made
with them: without, it sends at once and loses nothing).

`udpin://HOST:PORT` binds HOST:PORT and answers whoever sent last (the ground station then connects with
`udpout://HOST:PORT`; port 0 picks a free port, see `UdpLink.address`). `udpout://HOST:PORT` sends to a
ground station listening with `udpin://HOST:PORT`, the way PX4 SITL talks to QGroundControl.
"""

from __future__ import annotations

import contextlib
import heapq
import itertools
import random
import select
import socket
import time
from urllib.parse import urlsplit

from pymavlink.dialects.v20 import common as mavlink

from mission.mock.faults import Faults


def parse_url(url: str) -> tuple[str, str, int]:
    """(scheme, host, port) of a `udpin://` or `udpout://` URL; ValueError naming what is wrong."""
    parts = urlsplit(url)
    if parts.scheme not in ("udpin", "udpout"):
        raise ValueError(f"link URL {url!r}: scheme must be udpin:// or udpout://")
    try:
        port = parts.port
    except ValueError:
        port = None
    if not parts.hostname or port is None:
        raise ValueError(f"link URL {url!r}: expected udpin://HOST:PORT or udpout://HOST:PORT")
    return parts.scheme, parts.hostname, port


class UdpLink:
    """Encodes and decodes MAVLink messages over one UDP socket; with `faults`, loses and delays them and
    can drop out (`drop_for`)."""

    def __init__(self, url: str, faults: Faults | None = None, system_id: int = 1, component_id: int = 1):
        scheme, host, port = parse_url(url)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._peer: tuple[str, int] | None = None
        if scheme == "udpin":
            # No SO_REUSEADDR: with it, Linux may hand port 0 to two sockets at once, and a ground station
            # then talks to the wrong mock (UDP needs no reuse to bind again after a close).
            self._sock.bind((host, port))
        else:
            self._sock.bind((host, 0))
            self._peer = (host, port)
        self._sock.setblocking(False)
        self._mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self._mav.robust_parsing = True
        self._faults = faults
        self._rng = random.Random(None if faults is None else faults.seed)
        self._queue: list[tuple[float, int, bytes]] = []
        self._order = itertools.count()
        self._dead_until = 0.0
        self.mav = self._mav

    @property
    def address(self) -> tuple[str, int]:
        """The bound (host, port) of the socket."""
        host, port = self._sock.getsockname()[:2]
        return str(host), int(port)

    def fileno(self) -> int:
        """The socket's descriptor, so that one `select` can wait on several links."""
        return self._sock.fileno()

    def drop_for(self, seconds: float) -> None:
        """Lose everything both ways for `seconds` (wall clock), and what is queued to be sent: a fault
        hook, refused (RuntimeError) by a link made without `faults`."""
        if self._faults is None:
            raise RuntimeError("this mock link was made without faults: drop-outs are a test-only fault hook")
        self._dead_until = time.monotonic() + seconds
        self._queue.clear()

    def is_dead(self) -> bool:
        return time.monotonic() < self._dead_until

    def receive(self, timeout_s: float) -> list[mavlink.MAVLink_message]:
        """Messages that arrive within `timeout_s` and survive the injected loss."""
        ready, _, _ = select.select([self._sock], [], [], max(0.0, timeout_s))
        out: list[mavlink.MAVLink_message] = []
        if not ready:
            return out
        while True:
            try:
                data, addr = self._sock.recvfrom(65535)
            except (BlockingIOError, ConnectionRefusedError):
                return out
            if self.is_dead():
                continue
            if self._peer is None or self._peer != addr:
                self._peer = (str(addr[0]), int(addr[1]))
            for msg in self._mav.parse_buffer(data) or []:
                if msg.get_type() == "BAD_DATA":
                    continue
                loss = 0.0 if self._faults is None else self._faults.loss_in
                if loss and self._rng.random() < loss:
                    continue
                out.append(msg)

    def send(self, msg: mavlink.MAVLink_message) -> None:
        """Queue `msg` for the ground station, unless the injected loss takes it."""
        if self.is_dead() or self._peer is None:
            return
        data = msg.pack(self._mav)
        if self._faults is None:
            with contextlib.suppress(OSError):  # nobody listening yet: like UDP, lose it
                self._sock.sendto(data, self._peer)
            return
        if self._faults.loss_out and self._rng.random() < self._faults.loss_out:
            return
        heapq.heappush(self._queue, (time.monotonic() + self._faults.delay_s, next(self._order), data))
        self.flush()

    def flush(self) -> None:
        """Send every queued message whose delay has passed."""
        now = time.monotonic()
        while self._queue and self._queue[0][0] <= now:
            _, _, data = heapq.heappop(self._queue)
            if self._peer is not None:
                with contextlib.suppress(OSError):  # nobody listening yet: like UDP, lose it
                    self._sock.sendto(data, self._peer)

    def close(self) -> None:
        self._sock.close()
