"""Hook specifications for facegraph plugins (pluggy project name "facegraph"); docs/plugins.md lists them."""

import pluggy

hookspec = pluggy.HookspecMarker("facegraph")
hookimpl = pluggy.HookimplMarker("facegraph")


@hookspec
def facegraph_node_types():
    """Return a list of Node subclasses this plugin provides."""


@hookspec
def facegraph_regressors():
    """Return a list of stage-1 Regressor subclasses (plugins/face/regressor.py); each becomes a node and a `rig train --regressor`."""


@hookspec
def facegraph_port_types():
    """Return a list of PortType objects (engine/ports.py) this plugin's nodes use; names must be unique."""


@hookspec
def facegraph_models():
    """Return a list of ModelSpec entries (engine/models.py) for the model store: `facegraph models install NAME`."""


@hookspec
def facegraph_cli_commands():
    """Return a list of Command(add_parser, run) (engine/cli/commands.py): `facegraph NAME ...` subcommands."""
