"""A pure-Python client of MOOS's own wire protocol, as MOOS V10 speaks it.

:class:`MoosClient` connects to a MOOSDB over TCP, as an *asynchronous* V10
client (the DB pushes mail as soon as it is posted), registers for variables,
receives their mail into a queue and posts doubles and strings. It is the
groundwork of a live bridge that runs Synchron on-line against the real helm
and simulator: mail comes in on a reader thread (:meth:`MoosClient.fetch`,
:meth:`MoosClient.wait_mail`, the latest value of every variable in
:meth:`MoosClient.value`), posts go out on a writer thread, and every wait is in
MOOS time (simulated seconds under ``MOOSTimeWarp``).

The protocol (MOOS core, ``libMOOS/Comms``):

- handshake: the 32-byte protocol string ``ELKS CAN'T DANCE 2/8/10``
  (NUL-padded), then a packet with one ``MOOS_DATA`` message (key
  ``asynchronous``, string value the client's name, time the client's clock);
  the DB answers ``MOOS_WELCOME`` (community; double value the skew: DB time
  less the client's stamp; ``hostname=...`` in the aux source) or
  ``MOOS_POISON`` (string value the reason, e.g. a name already in use);
- a packet: int32 byte count (the whole packet), int32 message count, one
  byte compression flag (0), then the messages; all little-endian;
- a message: int32 byte count (the whole message), int32 id, char type
  (``N`` notify, ``R`` register, ``U`` unregister, ``*`` wildcard register,
  ``T`` timing, ``W`` welcome, ``K`` poison, ``i`` data, ``.`` null), char
  data type (``D`` double, ``S`` string, ``B`` binary), strings source,
  source aux, community, key (each int32 length + bytes), doubles time,
  value, value 2, then the string value;
- registration: ``R`` with key the variable and value the minimum interval
  between notifications (s, 0: every one); the DB answers at once with the
  current value when the variable has been written;
- timing: about once a second the client sends ``T`` (time: its clock); the
  DB sends it back with value its own clock and value 2 the delay it asks
  the client to keep between writes. The client keeps the skew (DB clock
  less its own) of the sample with the shortest round trip.

Time: MOOS time is ``wall clock x MOOSTimeWarp + skew``. The warp is given
(``time_warp``) or, when None, read from the welcome: the DB's clock over the
wall clock of the handshake (exact on one machine; rounded to 1e-6).

Example::

    with MoosClient("synchron_bridge", port=9000) as c:
        c.register("NAV_X"); c.register("NAV_Y")
        c.wait_for("NAV_X", timeout_s=10)      # simulated seconds
        c.post("SYNCHRON_STATUS", "started"); c.post("DRIFT_X", 0.3)
        x = c.value("NAV_X")
"""
from __future__ import annotations

import itertools
import socket
import struct
import threading
import time
from collections import deque
from dataclasses import dataclass

__all__ = ["MoosClient", "Message", "MoosError", "pack_message", "unpack_message", "pack_packet", "unpack_packet",
           "PROTOCOL"]

PROTOCOL = b"ELKS CAN'T DANCE 2/8/10"
_PROTOCOL_SIZE = 32
NOTIFY, REGISTER, UNREGISTER, WILDCARD_REGISTER, WILDCARD_UNREGISTER = "N", "R", "U", "*", "/"
TIMING, WELCOME, POISON, DATA, NULL, SERVER_REQUEST = "T", "W", "K", "i", ".", "Q"
DOUBLE, STRING, BINARY = "D", "S", "B"
_INT = struct.Struct("<i")
_HEAD = struct.Struct("<iiB")
_TIMING_PERIOD_S = 1.0      # wall seconds between timing messages
_SKEW_WINDOW = 20           # timing samples the skew is chosen from
_MAX_PACKET = 64 * 1024 * 1024


class MoosError(ConnectionError):
    """The MOOSDB refused the client, closed the connection, or answered nonsense."""


@dataclass(frozen=True)
class Message:
    """One MOOS message. ``kind``: message type character; ``value``: float
    for a double, str for a string (bytes for binary); ``time``: MOOS time (s)."""

    kind: str
    name: str
    value: object
    time: float
    source: str = ""
    source_aux: str = ""
    community: str = ""
    value2: float = 0.0
    ident: int = -1

    @property
    def is_double(self) -> bool:
        return isinstance(self.value, float)


# --------------------------------------------------------------------------- serialisation
def _pack_str(b: bytes) -> bytes:
    return _INT.pack(len(b)) + b


def pack_message(m: Message) -> bytes:
    """The bytes of one message (CMOOSMsg::Serialize)."""
    if isinstance(m.value, float):
        dtype, dval, sval = DOUBLE, m.value, b""
    elif isinstance(m.value, (bytes, bytearray)):
        dtype, dval, sval = BINARY, -1.0, bytes(m.value)
    else:
        dtype, dval, sval = STRING, -1.0, str(m.value).encode()
    body = (_INT.pack(m.ident) + m.kind.encode("ascii") + dtype.encode("ascii")
            + b"".join(_pack_str(s.encode()) for s in (m.source, m.source_aux, m.community, m.name))
            + struct.pack("<ddd", m.time, dval, m.value2) + _pack_str(sval))
    return _INT.pack(len(body) + 4) + body


def _str_at(buf: bytes, at: int) -> tuple[bytes, int]:
    (n,) = _INT.unpack_from(buf, at)
    if n < 0 or at + 4 + n > len(buf):
        raise MoosError("malformed MOOS message: a string runs past its message")
    return buf[at + 4:at + 4 + n], at + 4 + n


def unpack_message(buf: bytes, at: int = 0) -> tuple[Message, int]:
    """The message at ``buf[at:]`` and the offset after it."""
    (length,) = _INT.unpack_from(buf, at)
    end = at + length
    if length < 4 or end > len(buf):
        raise MoosError(f"malformed MOOS message: length {length} at offset {at} of {len(buf)}")
    (ident,) = _INT.unpack_from(buf, at + 4)
    kind, dtype = chr(buf[at + 8]), chr(buf[at + 9])
    pos = at + 10
    parts = []
    for _ in range(4):
        s, pos = _str_at(buf, pos)
        parts.append(s.decode("utf-8", "replace"))
    t, dval, dval2 = struct.unpack_from("<ddd", buf, pos)
    sval, pos = _str_at(buf, pos + 24)
    value = dval if dtype == DOUBLE else bytes(sval) if dtype == BINARY else sval.decode("utf-8", "replace")
    return Message(kind, parts[3], value, t, parts[0], parts[1], parts[2], dval2, ident), end


def pack_packet(messages) -> bytes:
    """A packet (CMOOSCommPkt::Serialize): header and the messages."""
    body = b"".join(pack_message(m) for m in messages)
    return _HEAD.pack(_HEAD.size + len(body), len(messages), 0) + body


def unpack_packet(buf: bytes) -> list[Message]:
    """The messages of a whole packet ``buf``."""
    total, count, compressed = _HEAD.unpack_from(buf, 0)
    if compressed:
        raise MoosError("compressed MOOS packets are not supported")
    out, at = [], _HEAD.size
    for _ in range(count):
        m, at = unpack_message(buf, at)
        out.append(m)
    return out


# --------------------------------------------------------------------------- the client
class MoosClient:
    """A MOOS V10 asynchronous client (see the module docstring).

    name : the client's name in the community (unique per MOOSDB).
    host, port : the MOOSDB's address.
    time_warp : MOOSTimeWarp; None reads it from the DB's welcome.
    timeout_s : wall-clock seconds to connect and to wait for the welcome.
    """

    def __init__(self, name: str, host: str = "localhost", port: int = 9000, *, time_warp: float | None = None,
                 timeout_s: float = 5.0):
        if not name or any(c.isspace() for c in name):
            raise ValueError(f"a MOOS client name must be non-empty without spaces, got {name!r}")
        self.name, self.host, self.port = name, host, int(port)
        self.timeout_s = float(timeout_s)
        self.time_warp = None if time_warp is None else float(time_warp)
        self.skew = 0.0
        self.community = ""
        self.db_host = ""
        self.write_delay_s = 0.0
        self._sock: socket.socket | None = None
        self._ids = itertools.count(1)
        self._mail: deque = deque()
        self._latest: dict = {}
        self._mail_cv = threading.Condition()
        self._out: deque = deque()
        self._out_cv = threading.Condition()
        self._subscriptions: dict = {}
        self._timing: deque = deque(maxlen=_SKEW_WINDOW)
        self._closed = threading.Event()
        self._error: Exception | None = None
        self._threads: list = []

    # ------------------------------------------------------------------ time
    def moos_time(self) -> float:
        """Now in MOOS time (s): wall clock x warp + skew."""
        return time.time() * (self.time_warp or 1.0) + self.skew

    def sleep(self, seconds: float) -> None:
        """Sleep ``seconds`` of MOOS time (simulated seconds)."""
        time.sleep(max(float(seconds), 0.0) / (self.time_warp or 1.0))

    # ------------------------------------------------------------------ connection
    @property
    def connected(self) -> bool:
        return self._sock is not None and not self._closed.is_set()

    def connect(self) -> "MoosClient":
        """Connect (trying again for up to ``timeout_s`` wall-clock seconds
        while nothing listens, as MOOS clients do while the DB starts),
        hand-shake and start the reader and writer threads; MoosError when the
        DB cannot be reached or refuses the client."""
        deadline = time.monotonic() + self.timeout_s
        while True:
            try:
                sock = socket.create_connection((self.host, self.port), timeout=self.timeout_s)
                break
            except OSError as exc:
                if time.monotonic() >= deadline:
                    raise MoosError(f"cannot reach a MOOSDB at {self.host}:{self.port}: {exc}") from None
                time.sleep(0.1)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        try:
            self._handshake(sock)
        except MoosError:  # (a ConnectionError: before OSError)
            sock.close()
            raise
        except (OSError, struct.error) as exc:
            sock.close()
            raise MoosError(f"handshake with {self.host}:{self.port} failed: {exc}") from None
        sock.settimeout(None)
        self._sock = sock
        self._closed.clear()
        for var, interval in self._subscriptions.items():
            self._queue(Message(REGISTER, var, float(interval), self.moos_time(), self.name))
        self._threads = [threading.Thread(target=self._read_loop, name=f"{self.name}-reader", daemon=True),
                         threading.Thread(target=self._write_loop, name=f"{self.name}-writer", daemon=True)]
        for t in self._threads:
            t.start()
        return self

    def _handshake(self, sock: socket.socket) -> None:
        sock.sendall(PROTOCOL.ljust(_PROTOCOL_SIZE, b"\0"))
        wall = time.time()
        stamp = wall * self.time_warp if self.time_warp else wall
        sock.sendall(pack_packet([Message(DATA, "asynchronous", self.name, stamp, self.name, ident=next(self._ids))]))
        reply = _read_packet(sock)
        if not reply:
            raise MoosError("the MOOSDB sent an empty welcome")
        w = reply[0]
        if w.kind == POISON:
            raise MoosError(f"the MOOSDB refused {self.name!r}: {w.value}")
        if w.kind != WELCOME:
            raise MoosError(f"expected a welcome from the MOOSDB, got message type {w.kind!r}")
        self.community = w.community
        self.db_host = w.source_aux.partition("hostname=")[2].split(",")[0]
        if self.time_warp is None:  # the DB's clock runs at warp x wall: read the warp off the skew
            self.time_warp = round((wall + float(w.value)) / wall, 6)
            self.skew = 0.0
        else:
            self.skew = float(w.value)

    def close(self) -> None:
        """Stop the threads and close the connection (idempotent)."""
        self._closed.set()
        with self._out_cv:
            self._out_cv.notify_all()
        sock, self._sock = self._sock, None
        if sock is not None:
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            sock.close()
        for t in self._threads:
            if t is not threading.current_thread():
                t.join(timeout=2.0)
        with self._mail_cv:
            self._mail_cv.notify_all()

    def __enter__(self) -> "MoosClient":
        return self.connect() if not self.connected else self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ subscriptions and posts
    def register(self, name: str, interval_s: float = 0.0) -> None:
        """Ask for ``name``'s mail, at most one per ``interval_s`` (s, 0: all);
        kept across reconnects."""
        if not name or any(c.isspace() for c in name):
            raise ValueError(f"a MOOS variable name must be non-empty without spaces, got {name!r}")
        self._subscriptions[name] = float(interval_s)
        if self.connected:
            self._queue(Message(REGISTER, name, float(interval_s), self.moos_time(), self.name))

    def unregister(self, name: str) -> None:
        self._subscriptions.pop(name, None)
        if self.connected:
            self._queue(Message(UNREGISTER, name, 0.0, self.moos_time(), self.name))

    def post(self, name: str, value, time_s: float | None = None) -> None:
        """Post ``value`` (a number: a double; a str: a string) to ``name``,
        stamped ``time_s`` (MOOS time; default now). A MOOS variable keeps the
        type of its first post: the DB drops a post of the other type."""
        if not self.connected:
            raise MoosError(self._error and f"not connected: {self._error}" or "not connected")
        if isinstance(value, bool) or not isinstance(value, (int, float, str, bytes, bytearray)):
            raise TypeError(f"MOOS posts doubles and strings, got {type(value).__name__} for {name}")
        v = float(value) if isinstance(value, (int, float)) else value
        self._queue(Message(NOTIFY, name, v, self.moos_time() if time_s is None else float(time_s), self.name))

    def _queue(self, m: Message) -> None:
        with self._out_cv:
            self._out.append(Message(m.kind, m.name, m.value, m.time, m.source, ident=next(self._ids)))
            self._out_cv.notify()

    # ------------------------------------------------------------------ mail
    def fetch(self) -> list[Message]:
        """Every mail message received since the last fetch, in order."""
        with self._mail_cv:
            out = list(self._mail)
            self._mail.clear()
        return out

    def value(self, name: str, default=None):
        """The latest value received for ``name`` (``default`` before any)."""
        m = self._latest.get(name)
        return default if m is None else m.value

    def latest(self, name: str) -> Message | None:
        return self._latest.get(name)

    def wait_mail(self, timeout_s: float) -> list[Message]:
        """Wait up to ``timeout_s`` of MOOS time for mail; returns what came (maybe nothing)."""
        deadline = time.monotonic() + max(timeout_s, 0.0) / (self.time_warp or 1.0)
        with self._mail_cv:
            while not self._mail and not self._closed.is_set():
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._mail_cv.wait(left)
        return self.fetch()

    def wait_for(self, name: str, predicate=None, timeout_s: float = 10.0) -> Message | None:
        """Wait up to ``timeout_s`` of MOOS time for the latest ``name`` to
        satisfy ``predicate(value)`` (default: to exist); the message, or None.
        Mail keeps queuing for :meth:`fetch` meanwhile."""
        deadline = time.monotonic() + max(timeout_s, 0.0) / (self.time_warp or 1.0)
        with self._mail_cv:
            while True:
                m = self._latest.get(name)
                if m is not None and (predicate is None or predicate(m.value)):
                    return m
                left = deadline - time.monotonic()
                if left <= 0 or self._closed.is_set():
                    return None
                self._mail_cv.wait(left)

    # ------------------------------------------------------------------ threads
    def _read_loop(self) -> None:
        sock = self._sock
        try:
            while not self._closed.is_set() and sock is not None:
                messages = _read_packet(sock)
                mail = []
                for m in messages:
                    if m.kind == TIMING:
                        self._on_timing(m)
                    elif m.kind == POISON:
                        raise MoosError(f"the MOOSDB closed the connection: {m.value}")
                    elif m.kind == NOTIFY:
                        mail.append(m)
                if mail:
                    with self._mail_cv:
                        self._mail.extend(mail)
                        for m in mail:
                            self._latest[m.name] = m
                        self._mail_cv.notify_all()
        except (OSError, MoosError, struct.error) as exc:
            if not self._closed.is_set():
                self._error = exc
        finally:
            self._closed.set()
            with self._mail_cv:
                self._mail_cv.notify_all()
            with self._out_cv:
                self._out_cv.notify_all()

    def _on_timing(self, m: Message) -> None:
        """A timing reply: time = our send stamp, value = the DB's clock, value 2 = the write delay it asks for."""
        rx = time.time() * (self.time_warp or 1.0)
        self._timing.append((rx - m.time, float(m.value) - 0.5 * (m.time + rx)))
        self.skew = min(self._timing)[1]
        self.write_delay_s = max(float(m.value2), 0.0)

    def _write_loop(self) -> None:
        last_timing = 0.0
        try:
            while not self._closed.is_set():
                with self._out_cv:
                    if not self._out:
                        self._out_cv.wait(min(_TIMING_PERIOD_S, 0.333))
                    batch = list(self._out)
                    self._out.clear()
                now = time.time()
                if now - last_timing >= _TIMING_PERIOD_S:
                    stamp = now * (self.time_warp or 1.0)  # our clock without the skew
                    batch.insert(0, Message(TIMING, "_async_timing", 0.0, stamp, self.name, ident=next(self._ids)))
                    last_timing = now
                if batch and self._sock is not None:
                    self._sock.sendall(pack_packet(batch))
                if self.write_delay_s > 0:
                    time.sleep(min(self.write_delay_s, 1.0))
        except OSError as exc:
            if not self._closed.is_set():
                self._error = exc
                self._closed.set()


def _recv_exact(sock: socket.socket, n: int) -> bytes:
    buf = bytearray()
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise MoosError("the MOOSDB closed the connection")
        buf += chunk
    return bytes(buf)


def _read_packet(sock: socket.socket) -> list[Message]:
    head = _recv_exact(sock, 4)
    (total,) = _INT.unpack(head)
    if not _HEAD.size <= total <= _MAX_PACKET:
        raise MoosError(f"malformed MOOS packet length {total}")
    return unpack_packet(head + _recv_exact(sock, total - 4))
