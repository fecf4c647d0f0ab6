"""edge_queue: the one rule for an input's queue policy and capacity (wire, then port, then defaults)."""

from facegraph.engine import build_graph
from facegraph.engine.edges import edge_queue


def test_the_wire_wins_then_the_port_then_the_mode_and_port_type():
    assert edge_queue("live", None, None, None, None, None) == ("latest", 1)
    assert edge_queue("offline", None, None, None, None, None) == ("block", 256)
    assert edge_queue("offline", None, None, None, None, 16) == ("block", 16)          # Frame edges
    assert edge_queue("live", None, None, None, None, 16) == ("latest", 1)             # block_capacity: block only
    assert edge_queue("live", None, None, "block", 8, None) == ("block", 8)            # the port's declaration
    assert edge_queue("live", "latest", 3, "block", 8, None) == ("latest", 3)          # the graph file's wire


def test_the_runtime_builds_its_queues_by_it():
    from facegraph.engine.runtime import Runtime

    graph = build_graph({"version": 1, "mode": "live", "nodes": [
        {"id": "s", "type": "source.sine", "config": {"count": 1}},
        {"id": "a", "type": "sink.null", "inputs": {"in": "s.weights"}},
        {"id": "b", "type": "sink.null", "inputs": {"in": {"from": "s.weights", "policy": "block", "capacity": 5}}}]})
    runtime = Runtime(graph)
    queues = {nid: [(e.policy, e.capacity) for e in runtime.runners[nid].inbox.edges] for nid in ("a", "b")}
    assert queues == {"a": [("latest", 1)], "b": [("block", 5)]}
