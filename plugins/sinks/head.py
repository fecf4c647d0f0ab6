"""Head pose and gaze in the conventions of the protocols the sinks speak.

facegraph's pose (values/face.py Pose) rotates the face into camera space: right-handed,
x to the image's right (the subject's left), y up, z toward the viewer, R = Rz(roll) Ry(yaw)
Rx(pitch); yaw > 0 turns toward the subject's left, pitch > 0 nods down, roll > 0 tilts
counter-clockwise in the image (toward the subject's right shoulder). Gaze (Gaze) uses the
same axes per eye, R = Ry(yaw) Rx(pitch).

Unity (VMC) is left-handed with the avatar's own axes: x its right, y up, z its forward. The
face looks along camera +z and its right is camera -x, so a rotation converts as F R F with
F = diag(-1, 1, 1): Unity's Euler angles become (x, y, z) = (pitch, -yaw, -roll), i.e. the
avatar turns to its own left when the subject turns to theirs (no mirroring).
"""

from __future__ import annotations

import math

import numpy as np

from facegraph.values.face import Gaze, Pose
from facegraph.values.pose import pose_is_finite, rotation_to_vector, vector_to_rotation

_FLIP_X = np.diag([-1.0, 1.0, 1.0])


def usable_pose(pose: Pose | None) -> bool:
    """A pose that can be sent: present and finite (else the sink sends "no face")."""
    return pose is not None and pose_is_finite(pose)


def usable_gaze(gaze: Gaze | None) -> bool:
    return gaze is not None and gaze.is_finite()


def eye_rotation(yaw_deg: float, pitch_deg: float) -> np.ndarray:
    """Ry(yaw) Rx(pitch) in camera axes, angles in degrees."""
    y, x = math.radians(yaw_deg), math.radians(pitch_deg)
    ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
    rx = np.array([[1, 0, 0], [0, math.cos(x), -math.sin(x)], [0, math.sin(x), math.cos(x)]])
    return ry @ rx


def to_unity(rotation: np.ndarray) -> np.ndarray:
    """A camera-space rotation as the same motion in Unity's left-handed avatar axes."""
    return _FLIP_X @ np.asarray(rotation, np.float64) @ _FLIP_X


def fraction(rotation: np.ndarray, amount: float) -> np.ndarray:
    """`amount` of a rotation about its own axis (0.5 twice composes to the whole)."""
    return vector_to_rotation(rotation_to_vector(rotation) * amount)


def live_link_angles(pose: Pose | None, gaze: Gaze | None) -> list[float]:
    """HeadYaw, HeadPitch, HeadRoll, LeftEyeYaw/Pitch/Roll, RightEyeYaw/Pitch/Roll in radians.

    Signs are ARKit's face axes, which are the camera axes above for a face toward the camera:
    yaw > 0 toward the subject's left, pitch > 0 down, roll > 0 toward the right shoulder.
    Eye roll is 0; a missing or non-finite pose or gaze gives zeros (facing forward).
    """
    head = [math.radians(a) for a in (pose.yaw, pose.pitch, pose.roll)] if usable_pose(pose) else [0.0] * 3
    if usable_gaze(gaze):
        eyes = [math.radians(gaze.left_yaw), math.radians(gaze.left_pitch), 0.0,
                math.radians(gaze.right_yaw), math.radians(gaze.right_pitch), 0.0]
    else:
        eyes = [0.0] * 6
    return head + eyes
