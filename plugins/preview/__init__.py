"""sink.preview: a live web page of a running graph (frame, landmarks, weights, pose, the rig in 3D)."""

from facegraph.engine.hookspecs import hookimpl, imported


@hookimpl
def facegraph_node_types():
    """This family's node types."""
    return imported("facegraph.plugins.preview.sink_preview:PreviewSink")


@hookimpl
def facegraph_cli_commands():
    """This family's `facegraph` subcommands."""
    return imported("facegraph.plugins.preview.preview_command:COMMAND")
