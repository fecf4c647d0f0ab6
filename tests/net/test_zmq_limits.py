"""source.zmq max_bytes in the socket (ZMQ_MAXMSGSIZE): an oversized message is dropped unread, the source lives on."""

import errno
import time

import numpy as np
import zmq

from facegraph.values.weights import Weights
from facegraph.plugins.net.wire import encode_end, encode_packet

from tests.support import finished
from tests.support.zmq import Receiver, publisher, tcp_endpoint, wait_subscribed

BIG = encode_packet(np.zeros((600, 800, 3), np.uint8), 99, 0.0, "flood")   # 1.44 MB of raw frame


def weights(seq):
    return encode_packet(Weights(("a",), np.array([0.5], np.float32)), seq, float(seq), "peer")


def test_a_connecting_source_drops_an_oversized_message_and_reconnects_to_the_same_sender(tmp_path):
    endpoint = tcp_endpoint()
    pub = publisher(endpoint, bind=True)
    rx = Receiver(tmp_path / "rx.jsonl", {"endpoint": endpoint, "max_bytes": 100_000, "type": "Any",
                                         "stop_on_end": True})
    try:
        assert wait_subscribed(pub)
        pub.send(weights(1))
        rx.wait_for(lambda: rx.seqs() == [1])
        pub.send(BIG)                    # libzmq closes this connection; the source opens a new one
        assert wait_subscribed(pub)      # ... which subscribes again (libzmq alone never would)
        pub.send(weights(2))
        pub.send(encode_end("peer"))
        assert finished(rx, 10).exit_code == 0 and rx.seqs() == [1, 2]
    finally:
        pub.close(0)
        if rx.thread.is_alive():
            rx.stop()


def test_a_binding_source_drops_the_flooding_peer_and_keeps_the_others(tmp_path):
    endpoint = tcp_endpoint()
    rx = Receiver(tmp_path / "rx.jsonl", {"endpoint": endpoint, "bind": True, "max_bytes": 100_000,
                                         "type": "Any", "stop_on_end": True})
    good, flood = publisher(endpoint), publisher(endpoint)
    try:
        assert wait_subscribed(good) and wait_subscribed(flood)
        flood.send(BIG)
        flood.send(weights(50))          # behind the big one: lost if already on the closed connection
        good.send(weights(1))
        rx.wait_for(lambda: 1 in rx.seqs())
        assert wait_subscribed(flood)    # the flooding peer reconnected by itself ...
        flood.send(weights(3))           # ... and what it sends now arrives
        rx.wait_for(lambda: 3 in rx.seqs())
        good.send(encode_end("good"))
        result = finished(rx, 10)
        seqs = rx.seqs()
        assert result.exit_code == 0 and 99 not in seqs and {1, 3} <= set(seqs) <= {1, 3, 50}
    finally:
        good.close(0)
        flood.close(0)
        if rx.thread.is_alive():
            rx.stop()


def rebind(endpoint: str):
    """A new sender on the endpoint a closed one held (libzmq frees the port asynchronously)."""
    deadline = time.monotonic() + 10
    while True:
        try:
            return publisher(endpoint, bind=True)
        except zmq.ZMQError as exc:
            if exc.errno != errno.EADDRINUSE or time.monotonic() > deadline:
                raise
            time.sleep(0.05)


def test_a_connecting_source_gets_a_restarted_sender_again(tmp_path):
    endpoint = tcp_endpoint()
    pub = publisher(endpoint, bind=True)
    rx = Receiver(tmp_path / "rx.jsonl", {"endpoint": endpoint, "stop_on_end": True})
    try:
        assert wait_subscribed(pub)
        pub.send(weights(1))
        rx.wait_for(lambda: rx.seqs() == [1])
        pub.close(0)                     # the sender goes away mid-stream ...
        pub = rebind(endpoint)           # ... and comes back on the same port
        assert wait_subscribed(pub)
        pub.send(weights(2))
        pub.send(encode_end("peer"))
        assert finished(rx, 10).exit_code == 0 and rx.seqs() == [1, 2]   # once each: one connection, not two
    finally:
        pub.close(0)
        if rx.thread.is_alive():
            rx.stop()
