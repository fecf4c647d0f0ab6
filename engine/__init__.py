"""facegraph runtime: node API, graph files, validation, scheduler, stats and CLI.

The Python API in one place::

    from facegraph.engine import load_graph
    graph = load_graph("graphs/demo.yaml", overrides=["out.path=-"])
    result = graph.run()
    print(result.stats.to_json())
"""

from facegraph.engine import log_text
from facegraph.engine.errors import ConfigError, GraphError, NodeError
from facegraph.engine.node import Input, Node, Output, Sink, Source
from facegraph.engine.packet import Packet
from facegraph.engine.config import Field, Schema
from facegraph.engine.graph import Graph, build_graph, load_graph

log_text.install()   # peer text in log lines is escaped, whoever configures the handlers

__all__ = [
    "ConfigError", "Field", "Graph", "GraphError", "Input", "Node", "NodeError", "Output",
    "Packet", "Schema", "Sink", "Source", "build_graph", "load_graph",
]
