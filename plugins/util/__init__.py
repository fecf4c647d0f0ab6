

from facegraph.engine.hookspecs import hookimpl


@hookimpl
def facegraph_node_types():
    """This family's node types; imported here, not at package import, so that a module of
    the family can import another family's module without a cycle."""
    from facegraph.plugins.util.delay import DelayNode
    return [DelayNode]
