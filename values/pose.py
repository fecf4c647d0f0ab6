"""Head-pose helpers: a Pose as a flat vector (for per-channel filters), mirroring, easing to neutral.

The vector is [yaw, pitch, roll, tx, ty, tz, rx, ry, rz]: the angles in degrees, the
translation, and the rotation matrix as a rotation vector (axis * angle, radians), which
filters like any other channel and turns back into a proper rotation matrix.
"""

from __future__ import annotations

import numpy as np

from facegraph.values.face import Pose

POSE_SIZE = 9


def rotation_to_vector(rotation: np.ndarray) -> np.ndarray:
    """Rotation matrix -> rotation vector (axis * angle), via a unit quaternion."""
    m = np.asarray(rotation, np.float64)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    # Shepperd's method: pick the largest component to divide by, for accuracy near 180 degrees
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array([(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s])
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = np.array([(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = np.array([(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s])
    if q[0] < 0:
        q = -q
    sin_half = float(np.linalg.norm(q[1:]))
    if sin_half < 1e-12:
        return np.zeros(3)
    angle = 2.0 * np.arctan2(sin_half, q[0])
    return q[1:] / sin_half * angle


def quaternion_xyzw(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w), w >= 0, of a rotation matrix."""
    v = rotation_to_vector(rotation)
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return (0.0, 0.0, 0.0, 1.0)
    axis = v / angle * np.sin(angle / 2)
    return (float(axis[0]), float(axis[1]), float(axis[2]), float(np.cos(angle / 2)))


def vector_to_rotation(vector: np.ndarray) -> np.ndarray:
    """Rotation vector -> rotation matrix (Rodrigues' formula)."""
    v = np.asarray(vector, np.float64)
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.eye(3)
    k = v / angle
    skew = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * skew + (1 - np.cos(angle)) * (skew @ skew)


def pose_to_vector(pose: Pose) -> np.ndarray:
    """The 9-channel vector of a pose (see the module docstring)."""
    return np.concatenate([[pose.yaw, pose.pitch, pose.roll], np.asarray(pose.translation, np.float64),
                           rotation_to_vector(pose.rotation)])


def vector_to_pose(vector: np.ndarray) -> Pose:
    """A Pose from its 9-channel vector."""
    v = np.asarray(vector, np.float64)
    return Pose(rotation=vector_to_rotation(v[6:9]), translation=v[3:6],
                yaw=float(v[0]), pitch=float(v[1]), roll=float(v[2]))


def pose_is_finite(pose: Pose) -> bool:
    return bool(np.isfinite([pose.yaw, pose.pitch, pose.roll]).all() and np.isfinite(pose.rotation).all()
                and np.isfinite(pose.translation).all())


_FLIP_X = np.diag([-1.0, 1.0, 1.0])


def mirror_pose(pose: Pose) -> Pose:
    """The pose seen in a mirror (x -> -x): yaw and roll change sign, pitch stays."""
    return Pose(rotation=_FLIP_X @ np.asarray(pose.rotation, np.float64) @ _FLIP_X,
                translation=np.asarray(pose.translation, np.float64) * [-1.0, 1.0, 1.0],
                yaw=-pose.yaw, pitch=pose.pitch, roll=-pose.roll)


def ease_pose(pose: Pose, amount: float) -> Pose:
    """Move a pose `amount` (0..1) of the way to facing the camera; the position stays.

    Angles shrink linearly and the rotation shrinks along its own axis (a slerp to identity).
    """
    keep = 1.0 - amount
    return Pose(rotation=vector_to_rotation(rotation_to_vector(pose.rotation) * keep),
                translation=pose.translation, yaw=pose.yaw * keep, pitch=pose.pitch * keep,
                roll=pose.roll * keep)


def blend_pose(a: Pose, b: Pose, amount: float) -> Pose:
    """A pose `amount` (0..1) of the way from `a` to `b` (channel-wise on the vector form)."""
    va, vb = pose_to_vector(a), pose_to_vector(b)
    return vector_to_pose(va + (vb - va) * amount)
