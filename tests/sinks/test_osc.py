"""sink.osc: exact VMC / ARKit addresses and values at a real python-osc server on loopback."""

import numpy as np
import pytest
from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_message import OscMessage

from facegraph.engine.errors import GraphError
from facegraph.engine.testing import run_node
from facegraph.values.weights import Weights
from tests.fakes.osc_receiver import OscReceiver, datagrams
from tests.support import ARKIT, free_port


def frames(n=3, names=ARKIT):
    rng = np.random.default_rng(1)
    return [Weights(tuple(names), rng.random(len(names)).astype(np.float32)) for _ in range(n)]


SHAPES_ONLY = {"status": False}  # the exact-message tests below look at the shapes alone


@pytest.fixture
def receiver():
    r = OscReceiver()
    yield r
    r.close()


def test_vmc_52_shapes_exact_addresses_and_values(receiver):
    items = frames(3)
    assert run_node("sink.osc", {**SHAPES_ONLY, "protocol": "vmc", "port": receiver.port}, items, input_type="Weights").exit_code == 0
    got = receiver.wait(3 * 53)
    expected = []
    for w in items:
        expected += [("/VMC/Ext/Blend/Val", (name, float(v))) for name, v in zip(w.names, w.values)]
        expected.append(("/VMC/Ext/Blend/Apply", ()))
    assert got == expected


def test_vmc_one_bundle_per_frame_with_float32_args(udp):
    items = frames(2, ["jawOpen", "eyeBlinkLeft"])
    run_node("sink.osc", {**SHAPES_ONLY, "port": udp.getsockname()[1]}, items, input_type="Weights")
    grams = datagrams(udp)
    assert len(grams) == 2 and all(OscBundle.dgram_is_bundle(g) for g in grams)
    contents = [m for m in OscBundle(grams[0])]
    assert [m.address for m in contents] == ["/VMC/Ext/Blend/Val"] * 2 + ["/VMC/Ext/Blend/Apply"]
    assert b",sf\x00" in contents[0].dgram  # string + 32-bit float, what VMC receivers require


def test_max_datagram_splits_with_apply_last(udp):
    items = frames(1)
    run_node("sink.osc", {**SHAPES_ONLY, "port": udp.getsockname()[1], "max_datagram": 600}, items, input_type="Weights")
    grams = datagrams(udp)
    assert len(grams) > 1 and all(len(g) <= 600 for g in grams)
    messages = [(m.address, tuple(m.params)) for g in grams for m in OscBundle(g)]
    assert messages[-1] == ("/VMC/Ext/Blend/Apply", ())
    assert [m[1][0] for m in messages[:-1]] == ARKIT
    assert [a for a, _ in messages].count("/VMC/Ext/Blend/Apply") == 1


def test_no_bundle_sends_single_messages(udp):
    run_node("sink.osc", {**SHAPES_ONLY, "port": udp.getsockname()[1], "bundle": False}, frames(1, ["a", "b"]), input_type="Weights")
    grams = datagrams(udp)
    assert [OscMessage(g).address for g in grams] == ["/VMC/Ext/Blend/Val", "/VMC/Ext/Blend/Val",
                                                      "/VMC/Ext/Blend/Apply"]


def test_arkit_per_shape_addresses(receiver):
    items = frames(2, ["jawOpen", "EyeBlinkLeft"])
    run_node("sink.osc", {**SHAPES_ONLY, "protocol": "arkit", "port": receiver.port, "prefix": "/face"}, items, input_type="Weights")
    got = receiver.wait(4)
    assert got == [(f"/face/{n}", (float(v),)) for w in items for n, v in zip(w.names, w.values)]


def test_arkit_single_message_in_rig_order(receiver):
    items = frames(2, ["b", "a", "c"])
    run_node("sink.osc", {**SHAPES_ONLY, "protocol": "arkit", "port": receiver.port, "prefix": "/rig/shapes", "single": True}, items, input_type="Weights")
    got = receiver.wait(2)
    assert got == [("/rig/shapes", tuple(float(v) for v in w.values)) for w in items]


def test_send_failures_are_counted_not_fatal(receiver):
    # 3,000 shapes in one bundle make a datagram over UDP's 64 KB: the kernel refuses every send.
    names = [f"shape_with_a_long_name_{i:04d}" for i in range(3000)]
    result = run_node("sink.osc", {**SHAPES_ONLY, "port": receiver.port}, frames(3, names), input_type="Weights")
    assert result.exit_code == 3 and result.stats.nodes["node"].errors == 3   # ran to the end; 3: a sink lost packets


def test_nobody_listening_is_a_counted_error_and_said(caplog):
    caplog.set_level("INFO", logger="facegraph")
    port = free_port()
    result = run_node("sink.osc", {**SHAPES_ONLY, "port": port}, frames(3, ["a"]), input_type="Weights")
    # the host's "port unreachable" to frame 1 fails the send of frame 2, which is lost and counted
    assert result.exit_code == 3 and result.stats.nodes["node"].errors >= 1
    assert f"nothing listens at 127.0.0.1:{port}" in caplog.text
    assert "refused: nothing was listening" in caplog.text


def test_bad_shape_name_for_an_address_is_a_counted_error(receiver):
    items = [Weights(("bad name",), np.array([0.5], np.float32)), Weights(("ok",), np.array([0.5], np.float32))]
    result = run_node("sink.osc", {**SHAPES_ONLY, "protocol": "arkit", "port": receiver.port}, items, input_type="Weights")
    assert result.stats.nodes["node"].errors == 1
    assert receiver.wait(1) == [("/face/ok", (0.5,))]


@pytest.mark.parametrize("config, field", [({"protocol": "vrc"}, "protocol"), ({"prefix": "face"}, "prefix"),
                                           ({"max_datagram": 10}, "max_datagram")])
def test_config_errors(config, field):
    with pytest.raises(GraphError, match=f"config '{field}'"):
        run_node("sink.osc", {**SHAPES_ONLY, **config}, [], input_type="Weights")


@pytest.mark.parametrize("protocol,single", [("vmc", False), ("arkit", False), ("arkit", True)])
def test_frame_encoder_bytes_equal_python_oscs_own_messages(protocol, single):
    from pythonosc.osc_message_builder import OscMessageBuilder

    from facegraph.plugins.sinks.osc import FrameEncoder

    def built(address, *args):
        builder = OscMessageBuilder(address=address)
        for arg in args:
            builder.add_arg(arg, "f" if isinstance(arg, float) else None)
        return builder.build().dgram

    encoder = FrameEncoder(protocol, "/face", single)
    for names in (ARKIT, ARKIT[:5], ["a_b", "mouthOpen"], []):   # a names change rebuilds the templates
        values = np.random.default_rng(len(names)).random(len(names)).astype(np.float32)
        floats = values.tolist()
        if protocol == "vmc":
            expected = [built("/VMC/Ext/Blend/Val", n, v) for n, v in zip(names, floats)] + [built("/VMC/Ext/Blend/Apply")]
        elif single:
            expected = [built("/face", *floats)]
        else:
            expected = [built(f"/face/{n}", v) for n, v in zip(names, floats)]
        assert encoder.messages(tuple(names), values) == expected
