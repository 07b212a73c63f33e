"""The BACnet client's requests end when it stops waiting: bacpypes3 would retransmit an
abandoned request (3 retries, 3 s apart) with an invoke ID the client has already reused, and
a late answer to it completed a newer request (the cause of an advance that was acknowledged
but never taken, seen after a device restart under load)."""

from __future__ import annotations

import socket
import threading
import time

import pytest

from semantic_mpc.field.bacnet_client import BACnetClient, FieldTimeout


def test_an_abandoned_request_is_not_sent_again():
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # a device that never answers
    sink.bind(("127.0.0.1", 0))
    sink.settimeout(0.1)
    port = sink.getsockname()[1]
    got: list[bytes] = []
    stop = threading.Event()

    def listen() -> None:
        while not stop.is_set():
            try:
                data, _ = sink.recvfrom(2048)
            except TimeoutError:
                continue
            got.append(data)

    th = threading.Thread(target=listen, daemon=True)
    th.start()
    sent = 0
    try:
        with BACnetClient(f"127.0.0.1:{port}", timeout_s=0.25) as c:
            t_end = time.monotonic() + 4.0  # past bacpypes3's 3 s retransmission
            while time.monotonic() < t_end:
                with pytest.raises(FieldTimeout, match="no answer within 0.25 s"):
                    c.read_property("analog-input,3")
                sent += 1
        time.sleep(0.3)
    finally:
        stop.set()
        th.join(2)
        sink.close()
    assert sent >= 10
    assert len(got) == sent  # one datagram per request: no retransmissions of its own
