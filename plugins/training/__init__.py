"""Stage-2 training: sample rig weights, build stage-1 data sets, fit and export the rig mapper."""

from facegraph.engine.hookspecs import hookimpl


@hookimpl
def facegraph_cli_commands():
    """This family's `facegraph` subcommands (imported when the parser is built)."""
    from facegraph.plugins.training.rig_command import COMMAND as rig
    return [rig]
