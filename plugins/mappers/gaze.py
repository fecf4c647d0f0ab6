"""Per-eye gaze from the ARKit eyeLook* scores of an expression, in degrees.

    left_yaw    = YAW_RANGE   * (eyeLookOutLeft  - eyeLookInLeft)
    right_yaw   = YAW_RANGE   * (eyeLookInRight  - eyeLookOutRight)
    left_pitch  = PITCH_RANGE * (eyeLookDownLeft  - eyeLookUpLeft)
    right_pitch = PITCH_RANGE * (eyeLookDownRight - eyeLookUpRight)

Signs follow facegraph.engine.face_values.Gaze: yaw > 0 looks toward the subject's left (the
left eye looks out, the right eye in), pitch > 0 looks down. A score of 1 is taken as the
eye's usual range of motion (30 degrees sideways, 25 up or down). Names match
case-insensitively (eyeLookOutLeft or EyeLookOutLeft); an expression without all eight
scores (e.g. landmark offsets alone) has no gaze.
"""

from __future__ import annotations

import math

import numpy as np

from facegraph.engine.face_values import FaceExpression, Gaze

YAW_RANGE = 30.0
PITCH_RANGE = 25.0
SCORES = tuple(f"eyelook{d}{side}" for side in ("left", "right") for d in ("in", "out", "up", "down"))


def _slots(names: tuple[str, ...]) -> tuple[int, ...] | None:
    position = {n.lower(): i for i, n in enumerate(names)}
    if not all(s in position for s in SCORES):
        return None
    return tuple(position[s] for s in SCORES)


class GazeReader:
    """Gaze of a face's expression, with the score positions cached per names tuple."""

    def __init__(self) -> None:
        self._names: tuple[str, ...] | None = None
        self._slots: tuple[int, ...] | None = None

    def __call__(self, face: FaceExpression) -> Gaze | None:
        if face.names is not self._names and face.names != self._names:
            self._names, self._slots = face.names, _slots(face.names)
        if self._slots is None:
            return None
        li, lo, lu, ld, ri, ro, ru, rd = np.asarray(face.values, np.float64)[list(self._slots)].tolist()
        gaze = Gaze(YAW_RANGE * (lo - li), PITCH_RANGE * (ld - lu), YAW_RANGE * (ri - ro), PITCH_RANGE * (rd - ru))
        return gaze if gaze.is_finite() else None


def gaze_rotation_angles(gaze: Gaze) -> tuple[tuple[float, float], tuple[float, float]]:
    """((left yaw, pitch), (right yaw, pitch)) in radians."""
    r = math.radians
    return (r(gaze.left_yaw), r(gaze.left_pitch)), (r(gaze.right_yaw), r(gaze.right_pitch))
