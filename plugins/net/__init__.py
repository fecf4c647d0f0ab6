"""Shared network helpers of the I/O nodes (ZeroMQ endpoints; the msgpack codec is plugins/wire.py)."""

from facegraph.engine.hookspecs import hookimpl


@hookimpl
def facegraph_cli_commands():
    """This family's `facegraph` subcommands (imported when the parser is built)."""
    from facegraph.plugins.net.keys_command import COMMAND as keys
    return [keys]
