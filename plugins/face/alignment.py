"""Landmarks into a canonical frame: a similarity fit on points that expressions move little.

    frame = CanonicalFrame(neutral_points)          # (478, 3) pixels of a neutral face
    offsets = frame.offsets(points)                  # (478, 3): aligned points minus the neutral

The neutral is centred on its stable points and scaled to unit RMS radius over them; a face
is fitted onto it by a 3D similarity (rotation, isotropic scale, translation; Umeyama's
least-squares solution) on the same stable points, so head pose and distance to the camera
drop out and what is left is expression, in units of face size.
"""

from __future__ import annotations

import numpy as np

# MediaPipe face-mesh points on the forehead, temples, upper cheek contour, nose bridge and the
# eye corners: bone-backed places that blinks, brows, smiles and the jaw barely move.
STABLE_POINTS = (10, 151, 9, 8, 168, 6, 197, 195, 108, 337, 67, 297, 109, 338, 69, 299, 104, 333,
                 127, 356, 162, 389, 21, 251, 54, 284, 103, 332, 234, 454, 33, 263, 133, 362, 1, 4, 5)
POINTS = 478
MIN_SPREAD = 1e-6   # RMS radius (pixels) below which a point set is degenerate


def similarity(source: np.ndarray, target: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(scale, rotation 3x3, translation) minimising |s R source + t - target|^2 (Umeyama 1991).

    ValueError when either set is degenerate (all points equal or collinear): no rotation is defined.
    """
    mu_s, mu_t = source.mean(0), target.mean(0)
    a, b = source - mu_s, target - mu_t
    var = float((a * a).sum() / len(a))
    if not np.isfinite(var) or var < MIN_SPREAD ** 2:
        raise ValueError("landmarks are degenerate: the stable points have zero spread")
    u, d, vt = np.linalg.svd(b.T @ a / len(a))
    if d[1] < 1e-9 * max(d[0], 1e-300):
        raise ValueError("landmarks are degenerate: the stable points are collinear")
    fix = np.ones(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        fix[2] = -1.0  # a reflection is not a head pose
    rotation = (u * fix) @ vt
    scale = float((d * fix).sum() / var)
    return scale, rotation, mu_t - scale * rotation @ mu_s


class CanonicalFrame:
    """A neutral face in canonical coordinates, and the alignment of other faces onto it."""

    def __init__(self, neutral: np.ndarray, stable: tuple[int, ...] = STABLE_POINTS):
        neutral = check_points(neutral)
        self.stable = np.asarray(stable)
        centred = neutral - neutral[self.stable].mean(0)
        radius = float(np.sqrt((centred[self.stable] ** 2).sum(1).mean()))
        if radius < MIN_SPREAD:
            raise ValueError("neutral landmarks are degenerate: the stable points have zero spread")
        self.neutral = centred / radius

    def align(self, points: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """(aligned points (478, 3), scale, rotation): `points` fitted onto the neutral's stable points."""
        points = check_points(points)
        scale, rotation, shift = similarity(points[self.stable], self.neutral[self.stable])
        return points @ (scale * rotation).T + shift, scale, rotation

    def offsets(self, points: np.ndarray) -> np.ndarray:
        """Aligned `points` minus the neutral, (478, 3) in units of the neutral's size."""
        return self.align(points)[0] - self.neutral


def check_points(points: np.ndarray) -> np.ndarray:
    """(478, 3) float64 finite landmarks, else ValueError."""
    points = np.asarray(points, np.float64)
    if points.shape != (POINTS, 3):
        raise ValueError(f"expected {POINTS} landmarks with x, y, z, found shape {points.shape}")
    if not np.isfinite(points).all():
        raise ValueError("landmarks contain NaN or infinite values")
    return points
