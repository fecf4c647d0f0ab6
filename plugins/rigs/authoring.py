"""Helpers for authoring blendshape rigs procedurally (used by graphs/rigs/facs50/generate.py).

Mesh parts (eyeballs, a mouth cavity) and deformation tools: smooth masks, Gaussian falloffs
and rotations with a per-vertex angle, so a jaw opens about a hinge instead of sliding.
Positions are (N, 3) float arrays in the rig's units (x right, y up, z toward the viewer).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from facegraph.values.easing import smoothstep


def gaussian(points: np.ndarray, centre: Sequence[float], radius: float, dims: Sequence[int] = (0, 1, 2)) -> np.ndarray:
    """exp(-d^2 / (2 r^2)) of each point's distance to `centre` over the axes in `dims`."""
    d = points[:, list(dims)] - np.asarray(centre, np.float64)[list(dims)]
    return np.exp(-(d * d).sum(1) / (2 * radius * radius))


def rotate(points: np.ndarray, origin: Sequence[float], axis: Sequence[float], angle: np.ndarray | float) -> np.ndarray:
    """Rotate points about the line through `origin` along `axis` by `angle` radians (scalar or per point)."""
    k = np.asarray(axis, np.float64)
    k = k / np.linalg.norm(k)
    p = points - np.asarray(origin, np.float64)
    angle = np.broadcast_to(np.asarray(angle, np.float64), (len(points),))[:, None]
    cos, sin = np.cos(angle), np.sin(angle)
    rotated = p * cos + np.cross(k, p) * sin + k * (p @ k)[:, None] * (1 - cos)
    return rotated + np.asarray(origin, np.float64)


def inside_polygon(points_xy: np.ndarray, polygon_xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Boolean per point: inside (or within `margin` of) a closed 2-D polygon."""
    contour = np.asarray(polygon_xy, np.float32).reshape(-1, 1, 2)
    return np.array([cv2.pointPolygonTest(contour, (float(x), float(y)), True) >= -margin
                     for x, y in points_xy])


def interpolate_contour_y(contour_xyz: np.ndarray, x: np.ndarray) -> np.ndarray:
    """y of an (open, x-monotonic) contour at each x, linearly interpolated."""
    order = np.argsort(contour_xyz[:, 0])
    return np.interp(x, contour_xyz[order, 0], contour_xyz[order, 1])


@dataclass
class MeshBuilder:
    """Accumulates mesh parts: vertices, triangles, colours, and a `parent` per vertex.

    A vertex with a parent copies the parent's delta in every shape (a cavity that follows
    the lips); -1 means it has its own (or no) motion.
    """

    vertices: list[np.ndarray] = field(default_factory=list)
    triangles: list[np.ndarray] = field(default_factory=list)
    colors: list[np.ndarray] = field(default_factory=list)
    parents: list[np.ndarray] = field(default_factory=list)
    count: int = 0

    def add(self, vertices, triangles, colors, parents=None) -> np.ndarray:
        """Add a part (triangles index the part's own vertices); returns the new vertex ids."""
        vertices = np.asarray(vertices, np.float64)
        ids = np.arange(self.count, self.count + len(vertices))
        self.vertices.append(vertices)
        self.triangles.append(np.asarray(triangles, np.int64).reshape(-1, 3) + self.count)
        self.colors.append(np.broadcast_to(np.asarray(colors, np.float64), vertices.shape).copy())
        self.parents.append(np.full(len(vertices), -1) if parents is None else np.asarray(parents))
        self.count += len(vertices)
        return ids

    def build(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return (np.concatenate(self.vertices), np.concatenate(self.triangles), np.concatenate(self.colors),
                np.concatenate(self.parents))


def eyeball(centre: Sequence[float], radius: float, ring_angles: Sequence[float], ring_colors: Sequence[Sequence[float]],
            segments: int = 24) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A sphere cap around the +z axis: a front pole, then rings at the given polar angles.

    Ring colours give a pupil, iris and sclera as rings (sharp where two rings are close).
    Triangles face outward. Returns (vertices, triangles, colours); vertex 0 is the pole.
    The first ring starting at polar angle 0 is the pole itself, coloured ring_colors[0].
    """
    centre = np.asarray(centre, np.float64)
    verts = [centre + (0, 0, radius)]
    cols = [ring_colors[0]]
    phis = np.arange(segments) * 2 * np.pi / segments
    for theta, col in zip(ring_angles, ring_colors):
        ring = np.stack([np.sin(theta) * np.cos(phis), np.sin(theta) * np.sin(phis), np.full(segments, np.cos(theta))], 1)
        verts.extend(centre + radius * ring)
        cols.extend([col] * segments)
    tris = []
    for s in range(segments):
        tris.append((0, 1 + s, 1 + (s + 1) % segments))
    for r in range(len(ring_angles) - 1):
        a, b = 1 + r * segments, 1 + (r + 1) * segments
        for s in range(segments):
            s1 = (s + 1) % segments
            tris.append((a + s, b + s, b + s1))
            tris.append((a + s, b + s1, a + s1))
    return np.array(verts), np.array(tris), np.array(cols, np.float64)


def cavity(loop: np.ndarray, depths: Sequence[float], shrink: Sequence[float], colors: Sequence[Sequence[float]]
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A closed bag behind a mouth opening: rings copied from `loop` (N, 3), pushed back by `depths`
    and shrunk toward the loop's centroid by `shrink`, closed by a centre vertex at the back.

    Triangles are double-sided (both windings), so the inside is visible whatever the deformation.
    Returns (vertices, triangles, colours, ring index per vertex; the cap is ring len(depths)).
    """
    centroid = loop.mean(0)
    n = len(loop)
    verts, cols, ring_of = [], [], []
    for r, (depth, s, col) in enumerate(zip(depths, shrink, colors)):
        ring = centroid + (loop - centroid) * s
        ring[:, 2] = loop[:, 2] - depth
        verts.extend(ring)
        cols.extend([col] * n)
        ring_of.extend([r] * n)
    verts.append(centroid - (0, 0, depths[-1] * 1.2 + 0.2))
    cols.append(colors[-1])
    ring_of.append(len(depths))
    tris = []
    for r in range(len(depths) - 1):
        for i in range(n):
            a, b, c, d = r * n + i, r * n + (i + 1) % n, (r + 1) * n + (i + 1) % n, (r + 1) * n + i
            tris += [(a, b, c), (a, c, d)]
    cap = len(verts) - 1
    last = (len(depths) - 1) * n
    tris += [(last + i, last + (i + 1) % n, cap) for i in range(n)]
    tris = np.array(tris)
    return np.array(verts), np.concatenate([tris, tris[:, ::-1]]), np.array(cols), np.array(ring_of)
