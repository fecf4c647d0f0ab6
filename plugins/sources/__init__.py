"""Sources: camera capture, image and video files, a test sine, and ZeroMQ streams from another process."""

from facegraph.engine.hookspecs import hookimpl, imported


@hookimpl
def facegraph_node_types():
    """This family's node types."""
    return imported(
        "facegraph.plugins.sources.camera:CameraSource",
        "facegraph.plugins.sources.image:ImageSource",
        "facegraph.plugins.sources.sine:SineSource",
        "facegraph.plugins.sources.video:VideoSource",
        "facegraph.plugins.sources.zmq:ZmqSource")


@hookimpl
def facegraph_cli_commands():
    """This family's `facegraph` subcommands."""
    return imported("facegraph.plugins.sources.devices_command:COMMAND")
