"""``bake/scheduler.py``: Dask scheduler addresses, checked, and peers probed before Dask is trusted.

Hostile peers and addresses through the command line are in hardening/test_bake_inputs.py.
"""

from __future__ import annotations

import contextlib
import socket
import struct
import threading
from collections.abc import Iterator

import pytest
from falloff.engine.bake import check_scheduler_address, probe_scheduler
from falloff.engine.errors import FalloffError

from .hardening import corpus as C
from .processes import deadline


def test_good_scheduler_addresses_pass():
    for a in ("tcp://10.0.0.5:8786", "10.0.0.5:8786", "tls://sched.example:8786", "tcp://[::1]:8786", "tcp://h"):
        assert check_scheduler_address(a) == a


@pytest.mark.parametrize("address", ["ucx://10.0.0.5:13337", "inproc://10.0.0.5/1234/1"])
def test_addresses_of_schemes_without_a_port_pass(address):
    assert check_scheduler_address(address) == address


@contextlib.contextmanager
def greeting_peer() -> Iterator[str]:
    """A peer that greets as a Dask scheduler does: an 8-byte little-endian length, then that many bytes."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)

    def serve() -> None:
        c, _ = srv.accept()
        with c:
            payload = b"\x82\xa2op\xa9handshake"
            c.sendall(struct.pack("<Q", len(payload)) + payload)
            c.recv(1)  # wait for the client to hang up

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    try:
        yield f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    finally:
        t.join(5)
        srv.close()


def test_probe_accepts_a_dask_greeting():
    with greeting_peer() as address, deadline(20):
        assert probe_scheduler(address, timeout=5) is None


def test_probe_names_a_refused_silent_or_foreign_peer(raises):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with raises(FalloffError, "cannot reach a dask scheduler", f"127.0.0.1:{port}"):
        probe_scheduler(f"tcp://127.0.0.1:{port}", timeout=2)
    with C.peer("silent") as address, deadline(20), raises(FalloffError, "did not answer within 0.5 s"):
        probe_scheduler(address, timeout=0.5)
    with C.peer("junk") as address, deadline(20), raises(FalloffError, "not a dask scheduler", "8786"):
        probe_scheduler(address, timeout=5)


def test_schemes_that_cannot_be_probed_are_left_to_dask():
    assert probe_scheduler("ucx://127.0.0.1:1", timeout=0.1) is None
    assert probe_scheduler("inproc://127.0.0.1/1/1", timeout=0.1) is None
