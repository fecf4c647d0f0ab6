"""Mapper nodes: stage-1 expression coefficients -> a rig's blendshape weights."""

from facegraph.engine.hookspecs import hookimpl


@hookimpl
def facegraph_node_types():
    """This family's node types; imported here, not at package import, so that a module of
    the family can import another family's module without a cycle."""
    from facegraph.plugins.mappers.calibration_sink import CalibrationSink
    from facegraph.plugins.mappers.linear import LinearMapper
    from facegraph.plugins.mappers.mlp import MlpMapper
    from facegraph.plugins.mappers.rename import RenameMapper
    from facegraph.plugins.mappers.vrm import VrmMapper
    return [CalibrationSink, LinearMapper, MlpMapper, RenameMapper, VrmMapper]


@hookimpl
def facegraph_cli_commands():
    """This family's `facegraph` subcommands (imported when the parser is built)."""
    from facegraph.plugins.mappers.calibrate_command import COMMAND as calibrate
    return [calibrate]
