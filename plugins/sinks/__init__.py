

from facegraph.engine.hookspecs import hookimpl


@hookimpl
def facegraph_node_types():
    """This family's node types; imported here, not at package import, so that a module of
    the family can import another family's module without a cycle."""
    from facegraph.plugins.sinks.csv import CsvSink
    from facegraph.plugins.sinks.ifacialmocap import IFacialMocapSink
    from facegraph.plugins.sinks.jsonl import JsonlSink
    from facegraph.plugins.sinks.livelink import LiveLinkSink
    from facegraph.plugins.sinks.maya import MayaSink
    from facegraph.plugins.sinks.null import NullSink
    from facegraph.plugins.sinks.osc import OscSink
    from facegraph.plugins.sinks.vtubestudio import VtubeStudioSink
    from facegraph.plugins.sinks.zmq import ZmqSink
    return [CsvSink, IFacialMocapSink, JsonlSink, LiveLinkSink, MayaSink, NullSink, OscSink, VtubeStudioSink, ZmqSink]
