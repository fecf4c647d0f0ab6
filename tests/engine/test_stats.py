"""End-to-end latency counts only packets stamped with a capture time; the --stats table's columns."""

import json

import numpy as np

from facegraph.engine.packet import Packet
from facegraph.engine.stats import GraphStats, LatencyRecorder, NodeStats
from facegraph.engine.testing import TESTING_TYPES, run_graph, source
from facegraph.values.weights import Weights
from tests.support.video import write_video


def e2e(spec):
    result = run_graph(spec, extra_types=TESTING_TYPES)
    assert result.exit_code == 0, result.message
    return result, result.stats.to_dict()["nodes"]["out"]["end_to_end_ms"]


def test_an_offline_video_has_no_end_to_end_latency(tmp_path):
    """Its t is media time running ahead of the wall clock (the -2851 ms of the issue)."""
    path = write_video(tmp_path / "take.avi", 20)
    result, measured = e2e({"version": 1, "mode": "offline", "nodes": [
        {"id": "src", "type": "source.video", "config": {"path": str(path)}},
        {"id": "out", "type": "sink.null", "inputs": {"in": "src.frame"}}]})
    assert measured is None and result.stats.nodes["out"].packets_in == 20
    row = next(line for line in result.stats.table().splitlines() if line.startswith("out "))
    assert row.split()[-2:] == ["-", "-"]


def test_a_paced_video_and_a_sine_are_measured(tmp_path):
    path = write_video(tmp_path / "take.avi", 5, fps=100.0)
    _, measured = e2e({"version": 1, "nodes": [
        {"id": "src", "type": "source.video", "config": {"path": str(path), "realtime": True}},
        {"id": "out", "type": "sink.null", "inputs": {"in": "src.frame"}}]})
    assert measured is not None and 0 <= measured["p50"] < 1000
    _, measured = e2e({"version": 1, "nodes": [
        {"id": "src", "type": "source.sine", "config": {"fps": 0, "count": 20}},
        {"id": "out", "type": "sink.null", "inputs": {"in": "src.weights"}}]})
    assert measured is not None and measured["p50"] >= 0


def test_an_animation_clock_is_not_a_capture_time():
    peak = Weights(("jawOpen",), np.array([1.0], np.float32))
    result, measured = e2e({"version": 1, "mode": "offline", "nodes": [
        source("src", [peak], "Weights"),
        {"id": "anim", "type": "animate.peak", "inputs": {"in": "src.out"},
         "config": {"fps": 30, "attack": 1, "hold": 1, "release": 1}},
        {"id": "out", "type": "sink.null", "inputs": {"in": "anim.out"}}]})
    assert result.stats.nodes["out"].packets_in == 90 and measured is None


def test_packets_keep_the_flag_and_explicit_stamps_are_not_captures():
    stamped = [Packet(i, i, 5.0 + i, "cam") for i in range(2)] + [Packet(9, 2, 7.0, "cam", True)]
    spec = {"version": 1, "nodes": [
        source("src", stamped),
        {"id": "mid", "type": "util.delay", "inputs": {"in": "src.out"}},
        {"id": "out", "type": "testing.collect", "inputs": {"in": "mid.out"}}]}
    result = run_graph(spec, extra_types=TESTING_TYPES)
    assert [p.captured for p in result.packets] == [False, False, True]
    assert result.stats.nodes["out"].end_to_end.count == 1   # t = 7.0 on the monotonic clock: hours ago


def test_table_columns_never_run_together():
    wide = NodeStats("a_very_long_node_identifier", "mapper.a_long_type_name_too")
    for v in (123456.789, 0.001):
        wide.processing.add(v)
    wide.packets_in = 123456789012
    sink = NodeStats("out", "sink.null", end_to_end=LatencyRecorder())
    sink.end_to_end.add(-2.851)
    lines = GraphStats({"wide": wide, "out": sink}, 1.0).table().splitlines()
    head = lines[0]
    assert len(head.replace("p50 ms", "p50_ms").replace("p95 ms", "p95_ms").replace("max ms", "max_ms")
               .replace("e2e p50", "e2e_p50").replace("e2e p95", "e2e_p95").split()) == 11
    for row in lines[2:4]:
        assert len(row.split()) == 11, row        # every cell separated from its neighbours
    assert "a_very_long_node_identifier  mapper.a_long_type_name_too" in lines[2]
    assert "123456789012" in lines[2] and "123456789.000" in lines[2] and "-2851.000" in lines[3]
    assert len({len(line) for line in lines[:2]}) == 1
    assert json.loads(GraphStats({"out": sink}, 1.0).to_json())["nodes"]["out"]["end_to_end_ms"]["p50"] == -2851.0


def test_latency_memory_is_fixed_from_the_first_sample():
    """A day-long graph keeps the same recorder memory as a minute-long one; percentiles are of the recent past."""
    from facegraph.engine.stats import LatencyRecorder

    recorder = LatencyRecorder(capacity=100)
    before = recorder._samples.nbytes
    for i in range(1000):
        recorder.add(0.001 if i < 900 else 0.005)
    assert recorder._samples.nbytes == before and recorder.count == 1000
    assert len(recorder.samples()) == 100
    assert recorder.summary_ms() == {"p50": 5.0, "p95": 5.0, "max": 5.0}     # the last 100 samples only
    fresh = LatencyRecorder(capacity=100)
    fresh.add(0.002)
    assert fresh.summary_ms()["p50"] == 2.0 and fresh.summary_ms()["max"] == 2.0
