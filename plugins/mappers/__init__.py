"""Mapper nodes: stage-1 expression coefficients -> a rig's blendshape weights."""

from facegraph.engine.hookspecs import hookimpl, imported


@hookimpl
def facegraph_node_types():
    """This family's node types."""
    return imported(
        "facegraph.plugins.mappers.calibration_sink:CalibrationSink",
        "facegraph.plugins.mappers.linear:LinearMapper",
        "facegraph.plugins.mappers.mlp:MlpMapper",
        "facegraph.plugins.mappers.rename:RenameMapper",
        "facegraph.plugins.mappers.vrm:VrmMapper")


@hookimpl
def facegraph_cli_commands():
    """This family's `facegraph` subcommands."""
    return imported("facegraph.plugins.mappers.calibrate_command:COMMAND")
