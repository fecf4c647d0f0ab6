"""Generic nodes any graph may use (util.delay)."""

from facegraph.engine.hookspecs import hookimpl, imported


@hookimpl
def facegraph_node_types():
    """This family's node types."""
    return imported("facegraph.plugins.util.delay:DelayNode")
