"""The protocols the I/O nodes speak, as a library: UDP peers, the OSC listener, ZeroMQ endpoints, CURVE
keys and the msgpack wire format, Maya's command port, VTube Studio's API. Its one command is `facegraph keys`."""

from facegraph.engine.hookspecs import hookimpl, imported


@hookimpl
def facegraph_cli_commands():
    """This family's `facegraph` subcommands."""
    return imported("facegraph.plugins.net.keys_command:COMMAND")
