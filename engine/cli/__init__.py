"""The `facegraph` command: main.py parses and runs it; the engine's own subcommands (batch, models) come
through this package's `facegraph_cli_commands` hook, as every family's do."""

from facegraph.engine.hookspecs import hookimpl


@hookimpl
def facegraph_cli_commands():
    """This family's `facegraph` subcommands (imported when the parser is built)."""
    from facegraph.engine.cli.batch_command import COMMAND as batch
    from facegraph.engine.cli.models_command import COMMAND as models
    return [batch, models]
