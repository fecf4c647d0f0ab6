"""The `facegraph` command: main.py parses and runs it; the engine's own subcommands (batch, init, models) come
through this package's `facegraph_cli_commands` hook, as every family's do."""

from facegraph.engine.hookspecs import hookimpl, imported


@hookimpl
def facegraph_cli_commands():
    """This family's `facegraph` subcommands."""
    return imported(
        "facegraph.engine.cli.batch_command:COMMAND",
        "facegraph.engine.cli.init_command:COMMAND",
        "facegraph.engine.cli.models_command:COMMAND")
