"""A rig's mesh once loaded (Geometry), the degenerate-triangle check and RigError, shared by every geometry reader.

The readers (gltf.py, obj.py) and the loader (geometry.py) import this module, and rig.py
imports them: the types live below all of them, so no import runs back up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from facegraph.engine.errors import FacegraphError


class RigError(FacegraphError):
    """A rig file or its geometry is wrong; the message names the file and the field."""


@dataclass
class Geometry:
    """A loaded mesh: neutral vertices (V, 3), triangles (F, 3), per-vertex colours (V, 3) in [0, 1],
    and one position delta per rig shape (S, V, 3), in the rig's shape order."""

    neutral: np.ndarray
    triangles: np.ndarray
    colors: np.ndarray
    deltas: np.ndarray

    def deformed(self, weights: np.ndarray) -> np.ndarray:
        """Vertex positions for a weight vector (S,): neutral + sum_i w_i * delta_i.

        When at most a third of the shapes have a non-zero weight (training samples activate 1-6),
        only their rows of the dense deltas are multiplied; otherwise all of them (one BLAS
        matrix-vector product). Measured on ict52 (15,340 vertices, 53 shapes, one core): full
        product 0.36 ms, active rows 0.07 ms at 1-6 active shapes; a sparse formulation (per-shape
        moving-vertex indices and values, `out[ids] += w * values`) took 0.28 ms there and 8 ms
        with all shapes active (full product 0.36 ms), so it is not used.
        """
        w = np.asarray(weights, np.float32).reshape(-1)
        if len(w) != len(self.deltas):
            raise ValueError(f"expected {len(self.deltas)} weights (one per shape), found {len(w)}")
        flat = self.deltas.reshape(len(self.deltas), -1)
        active = np.flatnonzero(w)
        moved = w[active] @ flat[active] if 3 * len(active) <= len(w) else w @ flat
        return self.neutral + moved.reshape(self.neutral.shape)


def degenerate_triangles(positions: np.ndarray, triangles: np.ndarray) -> tuple[int, str, int] | None:
    """None, or (index of the first degenerate triangle, why, how many): a repeated vertex, or no
    area (collinear corners: area <= 1e-12 x the squared bounding-box diagonal)."""
    t = np.asarray(triangles, np.int64).reshape(-1, 3)
    if not len(t):
        return None
    p = np.asarray(positions, np.float64)
    repeated = (t[:, 0] == t[:, 1]) | (t[:, 1] == t[:, 2]) | (t[:, 0] == t[:, 2])
    area = 0.5 * np.linalg.norm(np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]), axis=1)
    diagonal = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
    flat = repeated | (area <= 1e-12 * diagonal ** 2)
    if not flat.any():
        return None
    k = int(np.flatnonzero(flat)[0])
    return k, "a repeated vertex" if repeated[k] else "zero area", int(flat.sum())
