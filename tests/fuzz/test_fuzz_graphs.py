"""Graph validation on mutated graphs: one clean error (FacegraphError) or a valid graph, never a traceback or a hang."""

from __future__ import annotations

from hypothesis import given, strategies as st

from facegraph.engine.errors import FacegraphError
from facegraph.engine.graph import build_graph, load_graph
from facegraph.engine.registry import load_registry

from tests.support import REPO
from tests.support.fuzz import FUZZ, bounded_memory, edits, mutate, no_hang
GRAPHS = sorted((REPO / "graphs").glob("*.yaml"))
REGISTRY = load_registry()
TYPES = sorted(REGISTRY.types)
FIELDS = sorted({name for cls in REGISTRY.types.values() for name in cls.config_schema.fields})
PORTS = sorted({p for cls in REGISTRY.types.values() for p in (*cls.inputs, *cls.outputs)})

junk = st.recursive(st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=12)),
                    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner,
                                                                                         max_size=4)),
                    max_leaves=20)
ids = st.sampled_from(["src", "a", "b", "out", "", "a.b", "1"])
wire = st.one_of(st.builds(lambda n, p: f"{n}.{p}", ids, st.sampled_from(PORTS)), junk,
                 st.fixed_dictionaries({"from": st.builds(lambda n, p: f"{n}.{p}", ids, st.sampled_from(PORTS))},
                                       optional={"policy": st.sampled_from(["block", "latest", "x"]),
                                                 "capacity": st.integers(-2, 10)}))
config = st.dictionaries(st.sampled_from(FIELDS), junk, max_size=4)
node = st.fixed_dictionaries({"id": st.one_of(ids, junk), "type": st.one_of(st.sampled_from(TYPES), junk)},
                             optional={"config": st.one_of(config, junk),
                                       "inputs": st.one_of(st.dictionaries(st.sampled_from(PORTS), wire, max_size=3), junk),
                                       "on_error": st.sampled_from(["stop", "continue", 3])})
graphs = st.fixed_dictionaries({"version": st.sampled_from([1, 1, 1, 2, "1"]),
                                "nodes": st.one_of(st.lists(node, max_size=5), junk)},
                               optional={"mode": st.sampled_from(["live", "offline", "x"]), "extra": junk})


def builds_or_refuses(build) -> None:
    with no_hang(), bounded_memory(64 << 20):   # inputs are a few KB
        try:
            build()
        except FacegraphError as exc:
            assert str(exc).strip(), "an empty error message"


@FUZZ
@given(graphs)
def test_generated_graphs(doc):
    builds_or_refuses(lambda: build_graph(doc, REGISTRY))


@FUZZ
@given(st.sampled_from(GRAPHS), edits)
def test_shipped_graph_files_mutated(tmp_path_factory, graph, steps):
    path = tmp_path_factory.mktemp("g") / graph.name
    path.write_text(mutate(graph.read_text(), steps), encoding="utf-8")
    builds_or_refuses(lambda: load_graph(path, registry=REGISTRY))
