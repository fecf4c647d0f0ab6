

from facegraph.engine.hookspecs import hookimpl


@hookimpl
def facegraph_node_types():
    """This family's node types; imported here, not at package import, so that a module of
    the family can import another family's module without a cycle."""
    from .csv import CsvSink
    from .ifacialmocap import IFacialMocapSink
    from .jsonl import JsonlSink
    from .livelink import LiveLinkSink
    from .maya import MayaSink
    from .null import NullSink
    from .osc import OscSink
    from .vtubestudio import VtubeStudioSink
    from .zmq import ZmqSink
    return [CsvSink, IFacialMocapSink, JsonlSink, LiveLinkSink, MayaSink, NullSink, OscSink, VtubeStudioSink, ZmqSink]
