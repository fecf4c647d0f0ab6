"""Contracts of the generic nodes other work relies on: source.sine, util.delay, sink.jsonl, sink.null."""

import json
import math
import time

import numpy as np

from facegraph.engine import build_graph
from facegraph.engine.testing import TESTING_TYPES, run_graph, run_node, source
from facegraph.values.weights import Weights
from facegraph.plugins.util.delay import DelayNode


def sine_packets(config):
    return run_graph([{"id": "s", "type": "source.sine", "config": config}], "s.weights").packets


def test_sine_formula_names_and_seq():
    packets = sine_packets({"names": ["p", "q"], "fps": 0, "count": 300, "freq": 2.0})
    assert [p.seq for p in packets] == list(range(300))
    assert packets[0].value.names == ("p", "q")
    for n in (0, 7, 299):
        expected = [0.5 + 0.5 * math.sin(2 * math.pi * 2.0 * n / 30 + i * math.pi / 4) for i in range(2)]
        np.testing.assert_allclose(packets[n].value.values, expected, atol=1e-6)
    assert packets[0].value.values.dtype == np.float32
    ts = [p.t for p in packets]
    assert ts == sorted(ts)


def test_sine_rate_is_fps_when_set():
    packets = sine_packets({"names": ["a"], "fps": 100, "count": 20, "freq": 1.0})
    np.testing.assert_allclose(packets[10].value.values, [0.5 + 0.5 * math.sin(2 * math.pi * 10 / 100)], atol=1e-6)
    assert packets[-1].t - packets[0].t >= 0.18  # paced at 100 fps


def test_sine_noise_is_seeded_and_clipped():
    a = sine_packets({"fps": 0, "count": 500, "noise": 0.3, "seed": 4})
    b = sine_packets({"fps": 0, "count": 500, "noise": 0.3, "seed": 4})
    c = sine_packets({"fps": 0, "count": 500, "noise": 0.3, "seed": 5})
    va, vb, vc = (np.stack([p.value.values for p in x]) for x in (a, b, c))
    assert np.array_equal(va, vb) and not np.array_equal(va, vc)
    assert va.min() == 0.0 and va.max() == 1.0  # clipped, and the noise is large enough to hit both ends
    clean = np.stack([0.5 + 0.5 * np.sin(2 * np.pi * 0.5 * np.arange(500) / 30 + i * np.pi / 4) for i in range(3)], 1)
    assert 0.2 < float(np.std(va - clean)) < 0.3


def test_delay_sleeps_and_passes_values_unchanged():
    started = time.monotonic()
    assert run_node(DelayNode, {"ms": 20}, [1, "x", 2.5]).values == [1, "x", 2.5]
    assert time.monotonic() - started >= 0.06


def test_jsonl_encodes_weights_frames_and_flushes(tmp_path):
    out = tmp_path / "x.jsonl"
    frame = np.zeros((4, 6, 3), np.uint8)
    weights = Weights(("jawOpen", "smile"), np.array([0.25, 1.0], np.float32))
    spec = {"version": 1, "nodes": [
        {"id": "src", "type": "testing.list", "config": {"items": [weights, frame, {"k": np.float32(2.5)}]}},
        {"id": "out", "type": "sink.jsonl", "config": {"path": str(out)}, "inputs": {"in": "src.out"}}]}
    result = run_graph(spec, extra_types=TESTING_TYPES)
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert rows[0]["value"] == {"jawOpen": 0.25, "smile": 1.0} and rows[0]["seq"] == 0
    assert rows[1]["value"] == {"shape": [4, 6, 3]}
    assert rows[2]["value"] == {"k": 2.5}
    assert all(isinstance(r["t"], float) for r in rows)


def test_jsonl_refuses_nan_as_a_counted_error(tmp_path):
    out = tmp_path / "x.jsonl"
    bad = Weights(("a",), np.array([np.nan], np.float32))
    good = Weights(("a",), np.array([0.5], np.float32))
    spec = {"version": 1, "nodes": [
        source("src", [good, bad, good]),
        {"id": "out", "type": "sink.jsonl", "config": {"path": str(out)}, "inputs": {"in": "src.out"}}]}
    result = run_graph(spec, extra_types=TESTING_TYPES)
    assert result.stats.nodes["out"].errors == 1
    assert [json.loads(line)["seq"] for line in out.read_text().splitlines()] == [0, 2]


def test_null_sink_counts_everything():
    spec = {"version": 1, "nodes": [
        {"id": "s", "type": "source.sine", "config": {"fps": 0, "count": 50}},
        {"id": "n", "type": "sink.null", "inputs": {"in": "s.weights"}}]}
    result = build_graph(spec).run()
    assert result.stats.nodes["n"].packets_in == 50 and result.stats.nodes["n"].end_to_end.count == 50
