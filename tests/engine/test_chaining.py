"""Operator chaining: cheap one-input nodes run on the thread of the node before them, and nothing else changes."""

from __future__ import annotations

import threading

import pytest

from facegraph.engine import Field, Input, Node, NodeError, Output, Schema, build_graph
from facegraph.engine.errors import GraphError
from facegraph.engine.ports import SameAs
from facegraph.engine.testing import TESTING_TYPES, run_graph, source


class Slow(Node):
    """Not chainable: the head a chain grows from (as the face mesh is in the webcam graphs)."""

    type_name = "test.slow"
    inputs = {"in": Input()}
    outputs = {"out": Output(SameAs("in"))}

    def process(self, packets):
        return packets["in"].value


class Cheap(Node):
    """Chainable; records the thread it ran on; raises on `bad` values, fails the graph on `fatal`."""

    type_name = "test.cheap"
    chainable = True
    inputs = {"in": Input()}
    outputs = {"out": Output(SameAs("in"))}
    config_schema = Schema(bad=Field(list, [], "values that raise"), fatal=Field(int, -1, "value that fails"),
                           tick=Field(bool, False, "emit 'tick' from a ctx.after timer set at open"))
    threads: dict[str, set[str]] = {}

    def open(self, ctx):
        super().open(ctx)
        Cheap.threads[self.id] = set()
        self.closed = False

    def process(self, packets):
        Cheap.threads[self.id].add(threading.current_thread().name)
        value = packets["in"].value
        if self.config.tick and value == 0:   # a timer set while running, as filter.hold's are
            seq, t = packets["in"].seq, packets["in"].t
            self.ctx.after(0.05, lambda: self.emit("out", "tick", seq, t))
        if value in self.config.bad:
            raise ValueError(f"bad value {value}")
        if value == self.config.fatal:
            raise NodeError(f"cannot go on at {value}")
        return value

    def close(self):
        self.closed = True


EXTRA = [*TESTING_TYPES, Slow, Cheap]


@pytest.fixture(autouse=True)
def fresh_threads():
    Cheap.threads.clear()


def spec(chain: bool | None = None, **config) -> dict:
    graph = {"version": 1, "nodes": [
        source("src", list(range(50))),
        {"id": "slow", "type": "test.slow", "inputs": {"in": "src.out"}},
        {"id": "a", "type": "test.cheap", "inputs": {"in": "slow.out"}, "config": config},
        {"id": "b", "type": "test.cheap", "inputs": {"in": "a.out"}},
        {"id": "c", "type": "test.cheap", "inputs": {"in": "b.out"}},
        {"id": "sink", "type": "testing.collect", "inputs": {"in": "c.out"}}]}
    if chain is not None:
        graph["chain"] = chain
    return graph


def test_a_chain_runs_on_the_thread_of_the_node_before_it():
    result = run_graph(spec(), extra_types=EXTRA)
    assert result.exit_code == 0 and result.values == list(range(50))
    assert Cheap.threads == {"a": {"fg-slow"}, "b": {"fg-slow"}, "c": {"fg-slow"}}
    for nid in ("slow", "a", "b", "c"):   # stats stay per node
        stats = result.stats.nodes[nid]
        assert stats.packets_in == 50 and stats.packets_out == 50 and stats.processing.count == 50


def test_chain_false_keeps_a_thread_per_node():
    result = run_graph(spec(chain=False), extra_types=EXTRA)
    assert result.exit_code == 0 and result.values == list(range(50))
    assert Cheap.threads == {"a": {"fg-a"}, "b": {"fg-b"}, "c": {"fg-c"}}


def test_a_source_never_heads_a_chain():
    graph = {"version": 1, "nodes": [source("src", [1, 2, 3]),
                                     {"id": "a", "type": "test.cheap", "inputs": {"in": "src.out"}},
                                     {"id": "b", "type": "test.cheap", "inputs": {"in": "a.out"}}]}
    assert run_graph(graph, extra_types=EXTRA).exit_code == 0
    assert Cheap.threads == {"a": {"fg-a"}, "b": {"fg-a"}}


def test_errors_are_counted_on_the_chained_node_that_raised(caplog):
    result = run_graph(spec(bad=[3, 4]), extra_types=EXTRA)
    assert result.exit_code == 0 and result.values == [v for v in range(50) if v not in (3, 4)]
    assert result.stats.nodes["a"].errors == 2 and result.stats.nodes["slow"].errors == 0
    assert any("node 'a' (test.cheap): error at seq 3" in r.getMessage() for r in caplog.records)


def test_a_chained_node_that_fails_names_itself_and_everything_closes():
    graph = build_graph(spec(fatal=5), extra_types=EXTRA)
    result = graph.run()
    assert result.exit_code == 1 and result.message == "node 'a' (test.cheap): cannot go on at 5"
    assert all(graph.nodes[nid].closed for nid in ("a", "b", "c"))


def test_timers_of_a_chained_node_fire_on_the_head_thread():
    result = run_graph(spec(tick=True), extra_types=EXTRA)
    assert result.exit_code == 0 and "tick" in result.values   # emitted by a's ctx.after, reached the sink
    assert sorted(v for v in result.values if v != "tick") == list(range(50))


def test_a_fan_out_feeds_the_chained_node_and_the_queued_one_alike():
    graph = spec()
    graph["nodes"].append({"id": "other", "type": "testing.collect", "inputs": {"in": "slow.out"}})
    result = run_graph(graph, extra_types=EXTRA)
    assert result.exit_code == 0
    assert result.at("sink") == list(range(50)) and result.at("other") == list(range(50))
    assert Cheap.threads["a"] == {"fg-slow"}


@pytest.mark.parametrize("value", ["no", 1, "false"])
def test_the_chain_key_takes_only_true_or_false(value):
    with pytest.raises(GraphError, match=r"'chain': expected true or false, found") as err:
        build_graph(spec(chain=value), extra_types=EXTRA)
    assert "\n" not in str(err.value)
