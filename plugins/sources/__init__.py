

from facegraph.engine.hookspecs import hookimpl


@hookimpl
def facegraph_node_types():
    """This family's node types; imported here, not at package import, so that a module of
    the family can import another family's module without a cycle."""
    from facegraph.plugins.sources.camera import CameraSource
    from facegraph.plugins.sources.image import ImageSource
    from facegraph.plugins.sources.sine import SineSource
    from facegraph.plugins.sources.video import VideoSource
    from facegraph.plugins.sources.zmq import ZmqSource
    return [CameraSource, ImageSource, SineSource, VideoSource, ZmqSource]


@hookimpl
def facegraph_cli_commands():
    """This family's `facegraph` subcommands (imported when the parser is built)."""
    from facegraph.plugins.sources.devices_command import COMMAND as devices
    return [devices]
