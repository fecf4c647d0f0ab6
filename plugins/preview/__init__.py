"""sink.preview: a live web page of a running graph (frame, landmarks, weights, pose, the rig in 3D)."""

from facegraph.engine.hookspecs import hookimpl


@hookimpl
def facegraph_node_types():
    """This family's node types; imported here, not at package import, so that a module of
    the family can import another family's module without a cycle."""
    from facegraph.plugins.preview.sink_preview import PreviewSink
    return [PreviewSink]


@hookimpl
def facegraph_cli_commands():
    """This family's `facegraph` subcommands (imported when the parser is built)."""
    from facegraph.plugins.preview.preview_command import COMMAND as preview
    return [preview]
