"""Stage-2 training: sample rig weights, build stage-1 data sets, fit and export the rig mapper."""

from facegraph.engine.hookspecs import hookimpl, imported


@hookimpl
def facegraph_cli_commands():
    """This family's `facegraph` subcommands."""
    return imported("facegraph.plugins.training.rig_command:COMMAND")
