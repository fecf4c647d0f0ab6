"""The values every family shares: what flows on the edges of a face graph and the maths on it.

weights.py (Weights), face.py (Faces, Landmarks, Expression, Pose, Gaze), ports.py (their port
types, registered here through the `facegraph_port_types` hook), arkit.py (the 52 ARKit names),
pose.py (head-pose maths) and easing.py (blends of values). The engine knows none of them;
any family may import them without borrowing from another family.
"""

from facegraph.engine.hookspecs import hookimpl


@hookimpl
def facegraph_port_types():
    """Weights, Faces, Landmarks and Expression, for every graph."""
    from facegraph.values.ports import PORT_TYPES
    return list(PORT_TYPES)
