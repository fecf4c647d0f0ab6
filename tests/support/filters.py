"""Values for the filter tests: Weights, poses and Expressions (run them with facegraph.engine.testing)."""

from __future__ import annotations

import numpy as np

from facegraph.values.face import Expression, FaceExpression, Pose
from facegraph.values.weights import Weights


def weights(mapping: dict, face: bool = True) -> Weights:
    return Weights.from_dict(mapping, face=face)


def pose(yaw: float = 0.0, pitch: float = 0.0, roll: float = 0.0) -> Pose:
    """A pose whose rotation matches the angles (yaw about y, pitch about x, roll about z)."""
    y, p, r = np.radians([yaw, pitch, roll])
    ry = np.array([[np.cos(y), 0, np.sin(y)], [0, 1, 0], [-np.sin(y), 0, np.cos(y)]])
    rx = np.array([[1, 0, 0], [0, np.cos(p), -np.sin(p)], [0, np.sin(p), np.cos(p)]])
    rz = np.array([[np.cos(r), -np.sin(r), 0], [np.sin(r), np.cos(r), 0], [0, 0, 1]])
    return Pose(ry @ rx @ rz, [0.1, 0.0, 0.5], yaw, pitch, roll)


def expression(mapping: dict, head: Pose | None = None, track_id: int = 0) -> Expression:
    return Expression((FaceExpression(tuple(mapping), list(mapping.values()), head, track_id),), "test")


NO_FACE = Expression((), "test")


def filter_graph(type_name: str, config: dict | None = None, node_id: str = "f", mode: str | None = None):
    """source.sine -> `type_name` (id `node_id`, `config`) -> sink.null, built: a filter's config is checked as a
    graph's (a mistake raises GraphError)."""
    from facegraph.engine import build_graph

    spec = {"version": 1, **({"mode": mode} if mode else {}), "nodes": [
        {"id": "s", "type": "source.sine", "config": {"count": 1}},
        {"id": node_id, "type": type_name, "config": config or {}, "inputs": {"in": "s.weights"}},
        {"id": "o", "type": "sink.null", "inputs": {"in": f"{node_id}.out"}}]}
    return build_graph(spec)
