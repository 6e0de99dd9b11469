"""Fixtures shared by several test modules."""
from __future__ import annotations

import socket
import threading

import pytest


@pytest.fixture
def tcp_endpoint():
    """A factory of loopback TCP ports: ``tcp_endpoint(None)`` is a port nothing listens on;
    ``tcp_endpoint(reply)`` answers every connection with the bytes ``reply`` and closes it (a server that is
    not a dask scheduler). Every socket is closed when the test ends."""
    opened: list[socket.socket] = []

    def make(reply: bytes | None) -> int:
        sock = socket.socket()
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
        if reply is None:
            sock.close()
            return port
        sock.listen()
        opened.append(sock)

        def serve():
            while True:
                try:
                    conn, _ = sock.accept()
                except OSError:
                    return
                conn.sendall(reply)
                conn.close()

        threading.Thread(target=serve, daemon=True).start()
        return port

    yield make
    for sock in opened:
        sock.close()
