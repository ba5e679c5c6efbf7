"""Framing: b"EHP1", u32 LE header length, JSON header, u64 LE payload length, payload."""

import json
import os
import socket
import struct
import sys
import traceback

import numpy as np

# The protocol version this client speaks, (major, minor): 1.3 (checkpoints since 1.1, restores
# since 1.2, logged scalars since 1.3). It is also the package's version: pyproject.toml reads it with setuptools'
# `attr:`, which evaluates a literal statically (no numpy needed to build), so keep it one.
PROTOCOL_VERSION_INFO = (1, 3)
# Only the major number is exchanged and checked in the hello; the minor is informational.
PROTOCOL_VERSION = PROTOCOL_VERSION_INFO[0]
PROTOCOL_MINOR_VERSION = PROTOCOL_VERSION_INFO[1]
MAGIC = b"EHP1"
MAX_HEADER = 1 << 20
MAX_PAYLOAD = 256 << 20


class ProtocolError(Exception):
    """The peer sent something that is not a valid frame."""


class Observation:
    """One observation: ``pixels`` (uint8, [C, H, W], frames stacked oldest first) and/or
    ``state`` (float64, [n]); either may be None."""

    __slots__ = ("pixels", "state")

    def __init__(self, pixels, state):
        self.pixels = pixels
        self.state = state


class Connection:
    """The protocol socket with a buffered reader: most frames arrive in one system call."""

    def __init__(self, sock):
        self.socket = sock
        self._reader = sock.makefile("rb", buffering=1 << 20)

    def _recv_exact(self, n):
        buf = bytearray(n)
        view = memoryview(buf)
        got = 0
        while got < n:
            k = self._reader.readinto(view[got:])
            if not k:
                raise EOFError("connection closed")
            got += k
        return buf

    def recv(self):
        """Reads one frame; returns (header dict, payload bytearray)."""
        prefix = self._recv_exact(8)
        if prefix[:4] != MAGIC:
            raise ProtocolError("bad magic %r" % bytes(prefix[:4]))
        (hlen,) = struct.unpack_from("<I", prefix, 4)
        if hlen == 0 or hlen > MAX_HEADER:
            raise ProtocolError("header length %d" % hlen)
        rest = self._recv_exact(hlen + 8)
        header = json.loads(bytes(rest[:hlen]))
        if not isinstance(header, dict) or not isinstance(header.get("type"), str):
            raise ProtocolError("header is not an object with a type")
        (plen,) = struct.unpack_from("<Q", rest, hlen)
        if plen > MAX_PAYLOAD:
            raise ProtocolError("payload length %d" % plen)
        payload = self._recv_exact(plen) if plen else bytearray()
        return header, payload

    def send(self, header, payload=b""):
        """Writes one frame; the payload (any buffer) is not copied into the head."""
        h = json.dumps(header, separators=(",", ":")).encode()
        head = MAGIC + struct.pack("<I", len(h)) + h + struct.pack("<Q", len(payload))
        parts = [memoryview(head).cast("B"), memoryview(payload).cast("B")]
        while parts:
            n = self.socket.sendmsg(parts)
            while parts and n >= len(parts[0]):
                n -= len(parts[0])
                parts.pop(0)
            if parts and n:
                parts[0] = parts[0][n:]


def connect():
    """The Connection on the socket the harness passed in $EVALHARNESS_PROTOCOL_FD."""
    fd = os.environ.get("EVALHARNESS_PROTOCOL_FD")
    if fd is None:
        raise SystemExit(
            "evalharness_client: $EVALHARNESS_PROTOCOL_FD is not set; "
            "this program is started by evalharness (see docs/protocol.md)"
        )
    return Connection(socket.socket(fileno=int(fd)))


def recv(conn):
    """Reads one frame from a Connection; returns (header dict, payload bytearray)."""
    return conn.recv()


def send(conn, header, payload=b""):
    """Writes one frame to a Connection."""
    conn.send(header, payload)


def serve(session):
    """Runs one protocol session on the harness's socket, for either role: reads the harness's
    hello (refusing another protocol version), then calls ``session(conn, hello)``. Returns when
    the harness closes the connection. Any exception is answered with an ``error`` message (the
    harness stores it; the traceback goes to stderr) and the process exits 1."""
    conn = connect()
    try:
        hello, _ = recv(conn)
    except EOFError:
        return
    try:
        if hello.get("type") != "hello" or hello.get("protocol") != PROTOCOL_VERSION:
            raise RuntimeError("expected a protocol %d hello, got %r" % (PROTOCOL_VERSION, hello))
        session(conn, hello)
    except Exception as e:  # noqa: BLE001 -- every failure goes to the harness
        traceback.print_exc(file=sys.stderr)
        sys.stderr.flush()
        try:
            send(conn, {"type": "error", "message": "%s: %s" % (type(e).__name__, e)})
        except OSError:
            pass
        sys.exit(1)


def messages(conn):
    """The harness's requests, (header, payload) each, until it sends ``close`` or closes the
    connection."""
    while True:
        try:
            header, payload = recv(conn)
        except EOFError:
            return
        if header["type"] == "close":
            return
        yield header, payload


def observation_layout(spec):
    """(pixel shape or None, state length) from a hello's observation_spec."""
    pixels = spec.get("pixels")
    state = spec.get("state")
    shape = tuple(pixels["shape"]) if pixels else None
    return shape, (state["shape"][0] if state else 0)


def decode_observation(payload, shape, state_dim):
    """Splits a payload into an Observation (views into the payload, no copy)."""
    n_pix = int(np.prod(shape)) if shape else 0
    expected = n_pix + 8 * state_dim
    if len(payload) != expected:
        raise ProtocolError("observation payload of %d bytes, expected %d" % (len(payload), expected))
    pixels = np.frombuffer(payload, np.uint8, n_pix).reshape(shape) if shape else None
    state = np.frombuffer(payload, "<f8", state_dim, n_pix) if state_dim else None
    return Observation(pixels, state)


def encode_observation(obs):
    """The payload for an Observation: pixel bytes then float64 state."""
    parts = []
    if obs.pixels is not None:
        parts.append(np.ascontiguousarray(obs.pixels, np.uint8).tobytes())
    if obs.state is not None:
        parts.append(np.ascontiguousarray(obs.state, "<f8").tobytes())
    return b"".join(parts)
