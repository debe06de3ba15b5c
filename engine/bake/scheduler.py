"""A Dask scheduler's address, checked before anything is baked, and probed with a deadline before
Dask connects (Dask's own client may wait forever on a peer that never answers)."""

from __future__ import annotations

import socket
import ssl
import struct
import time
from typing import Any

from ..errors import FalloffError, qclip

SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")
DEFAULT_SCHEDULER_PORT = 8786
CONNECT_TIMEOUT = 10.0  # seconds for a scheduler to answer (Dask's own client may wait forever)


def check_scheduler_address(address: Any) -> str:
    """A Dask scheduler address as given (``tcp://host:8786``, ``host:8786``, ``tls://...``), checked.

    Raises
    ------
    FalloffError
        For anything that is not ``[scheme://]host[:port]`` with a known scheme and a port in
        1..65535, before any connection is tried.
    """
    if not isinstance(address, str) or not address.strip():
        raise FalloffError(f"a scheduler address must be text like 'tcp://10.0.0.5:8786', got {qclip(address, 80)}")
    a = address.strip()
    hint = "give it as tcp://HOST:PORT, e.g. tcp://10.0.0.5:8786"
    if len(a) > 512 or any(c.isspace() or not c.isprintable() for c in a):
        raise FalloffError(f"scheduler address {qclip(a, 80)} is not an address; {hint}")
    scheme, sep, rest = a.partition("://")
    if not sep:
        scheme, rest = "tcp", a
    if scheme not in SCHEMES:
        raise FalloffError(f"scheduler address {qclip(a, 80)} has an unknown scheme {qclip(scheme, 20)}; {hint}")
    if scheme == "inproc":
        return a
    host, port = _host_port(rest)
    if not host or port is None or not 1 <= port <= 65535 or "/" in host or "@" in host:
        raise FalloffError(f"scheduler address {qclip(a, 80)} needs a host and a port in 1..65535; {hint}")
    return a


def _host_port(rest: str) -> tuple[str, int | None]:
    if rest.startswith("["):  # [IPv6]:port
        host, _, tail = rest[1:].partition("]")
        port_s = tail[1:] if tail.startswith(":") else ("" if not tail else "x")
    elif rest.count(":") == 1:
        host, port_s = rest.split(":")
    else:
        host, port_s = rest, ""
    if not port_s:
        return host, DEFAULT_SCHEDULER_PORT
    return host, int(port_s) if port_s.isdigit() and len(port_s) <= 5 else None


def _recv_exactly(sock: Any, n: int, deadline: float) -> bytes:
    buf = bytearray()
    while len(buf) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        sock.settimeout(left)
        chunk = sock.recv(min(n - len(buf), 1 << 16))
        if not chunk:
            raise ConnectionError("the peer closed the connection")
        buf += chunk
    return bytes(buf)


def probe_scheduler(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """Check that a Dask scheduler answers at ``address`` within ``timeout`` seconds.

    ``distributed.Client`` waits forever on a peer that accepts and never answers, and over
    ``tcp://`` allocates whatever length a non-Dask peer (an HTTP server) seems to announce. So
    the peer is asked first, with a deadline: over ``tcp://`` the scheduler's length-prefixed
    greeting is read (and its length checked); over ``tls://`` / ``wss://`` the TLS handshake must
    be answered; over ``ws://`` an HTTP request. ``ucx://`` and ``inproc://`` are not probed.

    Raises
    ------
    FalloffError
        The peer refuses, stays silent, or greets with something that is not a Dask greeting.
    """
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme in ("ucx", "inproc"):
        return
    host, port = _host_port(rest)
    deadline = time.monotonic() + timeout
    silent = FalloffError(
        f"the peer at {qclip(address, 80)} accepted the connection but did not answer within {timeout:g} s: it is "
        "not a Dask scheduler (an HTTP server waits for a request), or it is stuck"
    )
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            if scheme in ("tls", "wss"):
                ctx = ssl.create_default_context()
                ctx.check_hostname = False
                ctx.verify_mode = ssl.CERT_NONE  # only "does it answer": Dask checks certificates itself
                sock.settimeout(max(deadline - time.monotonic(), 0.001))
                try:
                    with ctx.wrap_socket(sock, server_hostname=host):
                        return
                except ssl.SSLError:
                    return  # it answered (e.g. it wants a client certificate): Dask takes it from here
            if scheme == "ws":
                sock.sendall(f"GET / HTTP/1.1\r\nHost: {host}\r\n\r\n".encode("ascii", "replace"))
                _recv_exactly(sock, 1, deadline)
                return
            head = _recv_exactly(sock, 8, deadline)
            (size,) = struct.unpack("<Q", head)
            if not 0 < size <= 1 << 20:  # a greeting is a few hundred bytes
                raise FalloffError(
                    f"the peer at {qclip(address, 80)} is not a Dask scheduler: it sent {qclip(head, 40)}, "
                    "not a Dask greeting (is that the dashboard's HTTP port? the scheduler listens on 8786)"
                )
            _recv_exactly(sock, size, deadline)
    except TimeoutError:
        raise silent from None
    except OSError as exc:
        raise FalloffError(f"cannot reach a Dask scheduler at {qclip(address, 80)}: {exc.strerror or exc}") from None
