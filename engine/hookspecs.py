"""Hook specifications for facegraph plugins (pluggy project name "facegraph")."""

import pluggy

hookspec = pluggy.HookspecMarker("facegraph")
hookimpl = pluggy.HookimplMarker("facegraph")


@hookspec
def facegraph_node_types():
    """Return a list of Node subclasses this plugin provides."""


@hookspec
def facegraph_regressors():
    """Return a list of stage-1 Regressor subclasses (engine/regressor.py); each becomes a node and a `rig train --regressor`."""
