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


def test_a_live_join_of_a_slow_branch_still_finds_the_packet_it_needs():
    """camera -> slow face mesh -> regressor <- camera: the regressor's camera queue must still hold the frame
    the slow branch read (one packet would already be a later frame's, and nothing could be joined)."""
    from facegraph.engine import Input, Node, Output
    from facegraph.engine.testing import TESTING_TYPES, run_graph, source

    class Pair(Node):
        type_name = "test.pair"
        inputs = {"frame": Input(), "landmarks": Input()}
        outputs = {"out": Output()}

        def process(self, packets):
            return (packets["frame"].value, packets["landmarks"].value)

    run = run_graph({"version": 1, "mode": "live", "nodes": [
        source("cam", list(range(60)), fps=100),
        {"id": "mesh", "type": "util.delay", "inputs": {"in": "cam.out"}, "config": {"ms": 25}},
        {"id": "expr", "type": "test.pair", "inputs": {"frame": "cam.out", "landmarks": "mesh.out"}},
        {"id": "sink", "type": "testing.collect", "inputs": {"in": "expr.out"}}]}, extra_types=[*TESTING_TYPES, Pair])
    read = run.stats.nodes["mesh"].packets_out
    assert read >= 10 and all(frame == landmarks for frame, landmarks in run.values)
    assert len(run.values) >= read - 1            # every frame the mesh read was joined with its own frame
    assert edge_queue("live", None, None, None, None, None, joins=True) == ("latest", 4)
    assert edge_queue("live", None, 1, None, None, None, joins=True) == ("latest", 1)   # the wire still wins


def test_a_live_join_takes_the_newest_set_both_inputs_reached():
    from facegraph.engine.edges import Inbox
    from facegraph.engine.packet import Packet

    inbox = Inbox()
    frames, landmarks = inbox.add_edge("frame", "latest", 4), inbox.add_edge("landmarks", "latest", 4)
    frames.put_many([Packet(f"f{i}", i, float(i), "cam") for i in (5, 6, 7, 8)])
    landmarks.put_many([Packet(f"l{i}", i, float(i), "mesh") for i in (5, 6, 7)])   # a backlog behind a busy node
    (joined,) = inbox.next_sets(timeout=0)
    assert joined["frame"].value == "f7" and joined["landmarks"].value == "l7"   # not 5: the newest both reached
    assert inbox.unjoined == 4 and [p.seq for p in frames.queue] == [8]
