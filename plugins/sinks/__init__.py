"""Sinks: CSV takes, JSON lines, OSC (ARKit and VMC), Live Link Face, iFacialMocap, VTube Studio, Maya, ZeroMQ."""

from facegraph.engine.hookspecs import hookimpl, imported


@hookimpl
def facegraph_node_types():
    """This family's node types."""
    return imported(
        "facegraph.plugins.sinks.csv:CsvSink",
        "facegraph.plugins.sinks.ifacialmocap:IFacialMocapSink",
        "facegraph.plugins.sinks.jsonl:JsonlSink",
        "facegraph.plugins.sinks.livelink:LiveLinkSink",
        "facegraph.plugins.sinks.maya:MayaSink",
        "facegraph.plugins.sinks.null:NullSink",
        "facegraph.plugins.sinks.osc:OscSink",
        "facegraph.plugins.sinks.vtubestudio:VtubeStudioSink",
        "facegraph.plugins.sinks.zmq:ZmqSink")
