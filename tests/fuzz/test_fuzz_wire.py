"""The ZeroMQ wire decoder on hostile bytes: only WireError, never a hang, memory bounded by the input."""

from __future__ import annotations

import tracemalloc

import msgpack
import numpy as np
from hypothesis import given, strategies as st

from facegraph.values.weights import Weights
from facegraph.plugins.net.wire import WireError, decode_message, encode_packet

from tests.support.fuzz import FUZZ, no_hang

TYPES = ["Any", "Weights", "Frame", "Faces", "Landmarks", "Expression"]
scalars = st.one_of(st.none(), st.booleans(), st.integers(-2**63, 2**64 - 1), st.floats(), st.text(max_size=20),
                    st.binary(max_size=64))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=5),
                                                       st.dictionaries(st.text(max_size=8), inner, max_size=5)),
                      max_leaves=40)
# maps shaped like messages, with the fields a decoder looks at drawn from plausible and hostile values
fields = {"v": st.sampled_from([1, 1, 2, "1", None]), "kind": st.sampled_from(["packet", "end", "x", None]),
          "seq": st.one_of(st.integers(-5, 2**40), st.floats(), st.none()),
          "t": st.one_of(st.floats(), st.integers(-2**63, 2**63), st.text(max_size=3)),
          "source": st.one_of(st.text(max_size=8), st.integers(-2**63, 2**63)), "type": st.sampled_from(TYPES + ["Bogus", 3]),
          "payload": values}
messages = st.fixed_dictionaries({}, optional=fields)
# real encodings of every payload field replaced by something else
array = st.fixed_dictionaries({"dtype": st.sampled_from(["<f4", "<f8", "|u1", "<i8", "O", "<U3", "x"]),
                               "shape": st.lists(st.integers(-3, 2**31), max_size=4), "data": st.binary(max_size=64)})


def decodes_or_refuses(data: bytes, expect: str) -> None:
    tracemalloc.start()
    try:
        with no_hang():
            try:
                decode_message(data, expect)
            except WireError:
                pass
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 16 * 1024 * 1024 + 200 * len(data), f"decoding {len(data)} bytes took {peak} bytes"


@FUZZ
@given(st.binary(max_size=512), st.sampled_from(TYPES))
def test_random_bytes(data, expect):
    decodes_or_refuses(data, expect)


@FUZZ
@given(messages, st.sampled_from(TYPES))
def test_message_shaped_maps(message, expect):
    decodes_or_refuses(msgpack.packb(message, use_bin_type=True), expect)


@FUZZ
@given(st.sampled_from(["names", "values", "face", "pose", "gaze"]), st.one_of(values, array),
       st.sampled_from(["Weights", "Any"]))
def test_a_real_weights_message_with_one_field_replaced(field, replacement, expect):
    message = msgpack.unpackb(encode_packet(Weights(("a", "b"), np.array([0.1, 0.2], np.float32)), 1, 0.5, "s"))
    message["payload"][field] = replacement
    decodes_or_refuses(msgpack.packb(message, use_bin_type=True), expect)


@FUZZ
@given(st.sampled_from(["Frame", "Faces", "Landmarks", "Expression"]), array, values)
def test_arrays_and_structures_for_the_other_types(kind, arr, other):
    for payload in (arr, {"image_size": other, "faces": [{"points": arr, "box": arr, "values": arr}]},
                    {"jpeg": b"\xff\xd8\xff" + bytes(arr["data"]), "shape": arr["shape"]}, other):
        data = msgpack.packb({"v": 1, "kind": "packet", "seq": 1, "t": 0.0, "source": "s", "type": kind,
                              "payload": payload}, use_bin_type=True)
        decodes_or_refuses(data, kind)


def test_a_packet_whose_time_is_nan_or_infinite_is_refused():
    import math

    import pytest

    for bad in (math.nan, math.inf, -math.inf):
        raw = msgpack.unpackb(encode_packet(Weights.from_dict({"jawOpen": 0.5}), 1, 0.0, "src"), raw=False)
        raw["t"] = bad
        with pytest.raises(WireError, match="non-finite time"):
            decode_message(msgpack.packb(raw), "Weights")
