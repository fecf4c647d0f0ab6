

from facegraph.engine.hookspecs import hookimpl


@hookimpl
def facegraph_node_types():
    """This family's node types; imported here, not at package import, so that a module of
    the family can import another family's module without a cycle."""
    from .camera import CameraSource
    from .image import ImageSource
    from .sine import SineSource
    from .video import VideoSource
    from .zmq import ZmqSource
    return [CameraSource, ImageSource, SineSource, VideoSource, ZmqSource]
