"""Hook specifications for facegraph plugins (pluggy project name "facegraph"); docs/plugins.md lists them."""

import importlib

import pluggy

hookspec = pluggy.HookspecMarker("facegraph")
hookimpl = pluggy.HookimplMarker("facegraph")


def imported(*names: str) -> list:
    """The objects named "package.module:Name", imported now: a family's hooks name their node types,
    commands and models this way, so importing one module of a family never imports all the others."""
    found = []
    for name in names:
        module, _, attribute = name.partition(":")
        found.append(getattr(importlib.import_module(module), attribute))
    return found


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
    """Return a list of ModelSpec entries (engine/model_spec.py) for the model store: `facegraph models install NAME`."""


@hookspec
def facegraph_cli_commands():
    """Return a list of Command(add_parser, run) (engine/cli/commands.py): `facegraph NAME ...` subcommands."""
