"""ZeroMQ CURVE between graphs: `facegraph keys`, authenticated peers in, unknown keys and plaintext out."""

import logging
import os
import socket
import stat

import numpy as np
import pytest
import zmq
import zmq.auth
from zmq.utils import z85

from facegraph.engine import build_graph
from facegraph.plugins.net import keys
from facegraph.engine.errors import GraphError
from facegraph.values.weights import Weights
from facegraph.plugins.net.wire import encode_end, encode_packet

from tests.support import finished, free_port
from tests.support.zmq import Receiver, publisher, tcp_endpoint, wait_subscribed


@pytest.fixture
def store(tmp_path, monkeypatch):
    """A key store in tmp_path with pairs 'rx', 'tx', 'intruder'."""
    monkeypatch.setenv("FACEGRAPH_DATA_DIR", str(tmp_path / "data"))
    for name in ("rx", "tx", "intruder"):
        keys.new_pair(name)
    return tmp_path / "data" / "keys"


def weights(seq):
    return encode_packet(Weights(("a",), np.array([0.25], np.float32)), seq, 1.0 + seq, "peer")


def test_keys_commands_make_list_and_add(cli, tmp_path, monkeypatch):
    monkeypatch.setenv("FACEGRAPH_DATA_DIR", str(tmp_path))
    code, out, err = cli("keys", "new", "studio")
    assert code == 0, err
    public = out.split()[1]
    assert len(public) == 40 and len(z85.decode(public)) == 32
    secret = tmp_path / "keys" / "studio.key_secret"
    assert stat.S_IMODE(secret.stat().st_mode) == 0o600
    assert zmq.auth.load_certificate(secret) == keys.secret_pair("studio")   # ZeroMQ's own reader agrees
    assert cli("keys", "add", "laptop", public)[0] == 0
    code, out, _ = cli("keys", "list")
    assert f"laptop  {public}  public only" in out and f"studio  {public}  pair" in out
    code, _, err = cli("keys", "new", "studio")
    assert code == 1 and err.strip() == f"facegraph: key 'studio' exists in {tmp_path / 'keys'}; refusing to replace it"
    code, _, err = cli("keys", "add", "x", "not-a-key")
    assert code == 1 and len(err.strip().splitlines()) == 1 and "40 characters of Z85" in err
    code, _, err = cli("keys", "add", "y")
    assert code == 1 and err.strip().endswith("expected one PUBLIC_KEY (40 characters of Z85, from the peer's "
                                              "`facegraph keys list`), found 0 arguments")
    dashed = "-" + public[1:]                      # a key may begin with '-' (Z85): not taken for an option
    assert cli("keys", "add", "dash", dashed)[0] == 0 and keys.public_key("dash") == dashed.encode()
    code, _, err = cli("keys", "new", "../up")
    assert code == 1 and "no folders" in err


def test_an_authenticated_peer_gets_through_and_unknown_keys_and_plaintext_never_do(store, tmp_path, caplog):
    endpoint = tcp_endpoint()
    rx = Receiver(tmp_path / "rx.jsonl", {"endpoint": endpoint, "bind": True, "curve_key": "rx",
                                         "curve_clients": ["tx"]})
    server = keys.public_key("rx")
    intruder = publisher(endpoint, keys=keys.secret_pair("intruder"), server_key=server)
    plain = publisher(endpoint)
    good = publisher(endpoint, keys=keys.secret_pair("tx"), server_key=server)
    try:
        with caplog.at_level(logging.WARNING, logger="facegraph"):
            assert wait_subscribed(good)
            rx.wait_for(lambda: rx.errors() >= 2)           # both refused at the handshake
        assert not wait_subscribed(intruder, 300) and not wait_subscribed(plain, 300)
        for seq in range(3):
            intruder.send(weights(100 + seq))
            plain.send(weights(200 + seq))
        intruder.send(encode_end("intruder"))
        plain.send(encode_end("plain"))
        good.send(weights(1))
        good.send(weights(2))
        rx.wait_for(lambda: rx.seqs() == [1, 2])
        good.send(encode_end("tx"))      # honoured in a live graph: the peer is authenticated
        assert finished(rx, 10).exit_code == 0 and rx.seqs() == [1, 2]
        assert f"refused a peer with CURVE public key {keys.public_key('intruder').decode()}" in caplog.text
    finally:
        for pub in (intruder, plain, good):
            pub.close(0)
        if rx.thread.is_alive():
            rx.stop()


def test_sink_and_source_round_trip_encrypted_and_a_wrong_server_key_reads_nothing(store, tmp_path):
    endpoint = tcp_endpoint()
    sender = build_graph({"version": 1, "mode": "offline", "nodes": [
        {"id": "sine", "type": "source.sine", "config": {"fps": 0, "count": 20, "names": ["a"]}},
        {"id": "tx", "type": "sink.zmq", "inputs": {"in": "sine.weights"},
         "config": {"endpoint": endpoint, "curve_key": "tx", "curve_clients": ["rx"], "wait_subscribers": 1}}]})
    rx = Receiver(tmp_path / "rx.jsonl", {"endpoint": endpoint, "curve_key": "rx", "curve_server": "tx"},
                  mode="offline")
    spy = zmq.Context.instance().socket(zmq.SUB)          # claims the sender is the intruder's key
    spy.curve_publickey, spy.curve_secretkey = keys.secret_pair("rx")
    spy.curve_serverkey = keys.public_key("intruder")
    spy.subscribe(b"")
    spy.connect(endpoint)
    plain = zmq.Context.instance().socket(zmq.SUB)
    plain.subscribe(b"")
    plain.connect(endpoint)
    try:
        assert sender.run().exit_code == 0
        assert finished(rx, 10).exit_code == 0 and rx.seqs() == list(range(20))
        assert not spy.poll(300) and not plain.poll(300)
    finally:
        spy.close(0)
        plain.close(0)


def test_a_plaintext_live_receiver_ignores_end_unless_told(tmp_path):
    endpoint = tcp_endpoint()
    pub = publisher(endpoint, bind=True)
    rx = Receiver(tmp_path / "rx.jsonl", {"endpoint": endpoint})
    try:
        assert wait_subscribed(pub)
        pub.send(encode_end("someone"))
        pub.send(weights(5))
        rx.wait_for(lambda: rx.seqs() == [5])
        assert rx.thread.is_alive()
        assert rx.stop().exit_code == 0
    finally:
        pub.close(0)


def graph_error(config):
    with pytest.raises(GraphError) as caught:
        build_graph({"version": 1, "nodes": [{"id": "rx", "type": "source.zmq", "config": config}]})
    message = str(caught.value)
    assert "\n" not in message and "Traceback" not in message
    return message


def test_wrong_key_configs_are_one_line_errors(store):
    assert "config 'curve_key': no key 'rxx'" in graph_error({"curve_key": "rxx", "curve_server": "tx"})
    assert "did you mean 'rx'" in graph_error({"curve_key": "rxx", "curve_server": "tx"})
    assert "config 'curve_server': no key 'nobody'" in graph_error({"curve_key": "rx", "curve_server": "nobody"})
    assert "config 'curve_server': the connecting end needs" in graph_error({"curve_key": "rx"})
    assert "config 'curve_clients': the binding end needs" in graph_error({"curve_key": "rx", "bind": True})
    assert "config 'curve_clients[1]': no key 'ghost'" in graph_error(
        {"curve_key": "rx", "bind": True, "curve_clients": ["tx", "ghost"]})
    assert "config 'curve_server': needs curve_key" in graph_error({"curve_server": "tx"})
    assert "config 'conflate': not available on a binding CURVE source" in graph_error(
        {"curve_key": "rx", "bind": True, "curve_clients": ["tx"], "conflate": True})
    keys.add_public("peer", keys.public_key("tx").decode())
    assert "it is a peer's public key" in graph_error({"curve_key": "peer", "curve_server": "tx"})
    os.chmod(store / "rx.key_secret", 0o644)
    assert "is readable by others (mode 644); run chmod 600" in graph_error({"curve_key": "rx", "curve_server": "tx"})


def test_binding_beyond_loopback_without_curve_warns(caplog):
    port = free_port(socket.SOCK_STREAM)
    graph = build_graph({"version": 1, "nodes": [
        {"id": "sine", "type": "source.sine", "config": {"count": 1, "fps": 0}},
        {"id": "tx", "type": "sink.zmq", "inputs": {"in": "sine.weights"},
         "config": {"endpoint": f"tcp://*:{port}", "linger": 0}}]})
    with caplog.at_level(logging.WARNING, logger="facegraph"):
        assert graph.run().exit_code == 0
    assert f"node 'tx': tcp://*:{port} is bound beyond this machine without CURVE" in caplog.text
    caplog.clear()
    graph = build_graph({"version": 1, "nodes": [
        {"id": "sine", "type": "source.sine", "config": {"count": 1, "fps": 0}},
        {"id": "tx", "type": "sink.zmq", "inputs": {"in": "sine.weights"},
         "config": {"endpoint": tcp_endpoint(), "linger": 0}}]})   # libzmq frees `port` later
    with caplog.at_level(logging.WARNING, logger="facegraph"):
        assert graph.run().exit_code == 0
    assert "beyond this machine" not in caplog.text
