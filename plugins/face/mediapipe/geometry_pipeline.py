"""Head pose from landmarks: MediaPipe's geometry pipeline (perspective unprojection + weighted Procrustes).

Sources: face_geometry/libs/geometry_pipeline.cc (ScreenToMetricSpaceConverter) and
libs/procrustes_solver.cc; environment from face_geometry_from_landmarks_graph.cc:
TOP_LEFT origin, vertical FOV 63 degrees, near 1. Only the first 468 landmarks are used.
The result is MediaPipe's 4x4 facial transformation matrix (row-major, cm, the canonical
face -> camera space, scale folded into the rotation block).
"""

from __future__ import annotations

import math

import numpy as np

from facegraph.plugins.face.mediapipe.canonical_face import CanonicalFace


def weighted_procrustes(src: np.ndarray, dst: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """4x4 [sR | t] minimising sum w_i |s R src_i + t - dst_i|^2; src, dst are (3, N).

    Weighted orthogonal Procrustes with scale (Akca 2003), reflection fixed as MediaPipe's solver.
    """
    sqrt_w = np.sqrt(weights)
    total = weights.sum()
    ws = src * sqrt_w
    wd = dst * sqrt_w
    centre = (ws * sqrt_w).sum(1) / total
    centred = ws - centre[:, None] * sqrt_w[None]
    u, _, vt = np.linalg.svd(wd @ centred.T)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        u[:, 2] *= -1
    rotation = u @ vt
    scale = ((rotation @ centred) * wd).sum() / (centred * ws).sum()
    scaled = scale * rotation
    matrix = np.eye(4)
    matrix[:3, :3] = scaled
    matrix[:3, 3] = ((wd - scaled @ ws) * sqrt_w).sum(1) / total
    return matrix


class PoseSolver:
    """Fits the canonical face to one face's landmarks; call with normalised (N>=468, 3) points."""

    def __init__(self, face: CanonicalFace, vertical_fov_deg: float = 63.0, near: float = 1.0):
        self.count = len(face.vertices)           # 468: iris points are not part of the fit
        # only the weighted landmarks (33) move the fit: solving on them alone gives the same
        # result as MediaPipe's solve over all 468 points with zero weights, in a fraction of the time
        self.used = np.flatnonzero(face.weights > 0)
        self.canonical = face.vertices[self.used].T.copy()   # (3, 33)
        self.weights = face.weights[self.used]
        self.near = near
        self.h_near = 2 * near * math.tan(0.5 * math.radians(vertical_fov_deg))

    def matrix(self, points: np.ndarray, img_w: int, img_h: int) -> np.ndarray:
        """The 4x4 facial transformation matrix for normalised landmarks of a W x H image."""
        h_near = self.h_near
        w_near = img_w * h_near / img_h
        points = np.asarray(points, np.float64)
        depth_offset = points[:self.count, 2].mean() * w_near       # mean depth of all 468 points
        screen = points[self.used].T.copy()                         # (3, 33)
        screen[1] = 1.0 - screen[1]                                 # TOP_LEFT origin: flip y
        screen *= np.array([w_near, h_near, w_near])[:, None]       # z scaled like x
        screen[0] -= 0.5 * w_near
        screen[1] -= 0.5 * h_near

        def scale_of(target):
            return np.linalg.norm(weighted_procrustes(self.canonical, target, self.weights)[:3, 0])

        def unproject(scale):
            p = screen.copy()
            p[2] = (p[2] - depth_offset + self.near) / scale
            p[0] *= p[2] / self.near
            p[1] *= p[2] / self.near
            p[2] *= -1.0                                            # change handedness
            return p

        flipped = screen.copy()
        flipped[2] *= -1.0
        first = scale_of(flipped)
        second = scale_of(unproject(first))
        return weighted_procrustes(self.canonical, unproject(first * second), self.weights)


def euler_degrees(rotation: np.ndarray) -> tuple[float, float, float]:
    """(yaw, pitch, roll) in degrees from a rotation (scale is divided out), R = Rz(roll) Ry(yaw) Rx(pitch)."""
    r = rotation / np.linalg.norm(rotation[:, 0])
    pitch = math.degrees(math.atan2(r[2, 1], r[2, 2]))
    yaw = math.degrees(math.asin(-max(-1.0, min(1.0, r[2, 0]))))
    roll = math.degrees(math.atan2(r[1, 0], r[0, 0]))
    return yaw, pitch, roll
