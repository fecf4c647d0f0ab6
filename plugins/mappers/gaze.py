"""Per-eye gaze of an expression, in degrees: from the ARKit eyeLook* scores, else the iris offsets.

    left_yaw    = YAW_RANGE   * (eyeLookOutLeft  - eyeLookInLeft)
    right_yaw   = YAW_RANGE   * (eyeLookInRight  - eyeLookOutRight)
    left_pitch  = PITCH_RANGE * (eyeLookDownLeft  - eyeLookUpLeft)
    right_pitch = PITCH_RANGE * (eyeLookDownRight - eyeLookUpRight)

Signs follow facegraph.values.face.Gaze: yaw > 0 looks toward the subject's left (the
left eye looks out, the right eye in), pitch > 0 looks down. A score of 1 is taken as the
eye's usual range of motion (30 degrees sideways, 25 up or down). Names match
case-insensitively (eyeLookOutLeft or EyeLookOutLeft).

Without the scores, landmark offsets (regressor.geometry: p468x ... in percent of the face's
RMS radius, image axes x right, y down) give the gaze from the iris centres, 473 the left
eye's and 468 the right's, moved off the neutral by (dx, dy):

    yaw = asin(dx / 100 * FACE_RADIUS_CM / EYEBALL_RADIUS_CM), pitch likewise from dy

with the canonical face's RMS radius over the alignment points (5.92 cm) and a 1.2 cm eyeball.
On the facs50 rig looking sideways the two readings agree within 10 degrees (26 and 25 by
the scores, 28 and 28-35 by the irises; tests/plugins/face/test_head_pose_render.py).
An expression with neither has no gaze.
"""

from __future__ import annotations

import math

import numpy as np

from facegraph.values.face import FaceExpression, Gaze

YAW_RANGE = 30.0
PITCH_RANGE = 25.0
SCORES = tuple(f"eyelook{d}{side}" for side in ("left", "right") for d in ("in", "out", "up", "down"))
IRIS = ("p473x", "p473y", "p468x", "p468y")   # left iris centre, right iris centre (MediaPipe's indices)
FACE_RADIUS_CM = 5.92     # RMS radius of plugins/face/alignment.STABLE_POINTS on the canonical face
EYEBALL_RADIUS_CM = 1.2


def _slots(names: tuple[str, ...]) -> tuple[str, tuple[int, ...]] | None:
    position = {n.lower(): i for i, n in enumerate(names)}
    for kind, wanted in (("scores", SCORES), ("iris", IRIS)):
        if all(s in position for s in wanted):
            return kind, tuple(position[s] for s in wanted)
    return None


def _angle(offset_percent: float) -> float:
    ratio = offset_percent / 100.0 * FACE_RADIUS_CM / EYEBALL_RADIUS_CM
    return math.degrees(math.asin(max(-1.0, min(1.0, ratio))))


class GazeReader:
    """Gaze of a face's expression, with the score positions cached per names tuple."""

    def __init__(self) -> None:
        self._names: tuple[str, ...] | None = None
        self._slots: tuple[str, tuple[int, ...]] | None = None

    def __call__(self, face: FaceExpression) -> Gaze | None:
        if face.names is not self._names and face.names != self._names:
            self._names, self._slots = face.names, _slots(face.names)
        if self._slots is None:
            return None
        kind, slots = self._slots
        picked = np.asarray(face.values, np.float64)[list(slots)].tolist()
        if kind == "iris":
            gaze = Gaze(*(_angle(v) for v in picked))
            return gaze if gaze.is_finite() else None
        li, lo, lu, ld, ri, ro, ru, rd = picked
        gaze = Gaze(YAW_RANGE * (lo - li), PITCH_RANGE * (ld - lu), YAW_RANGE * (ri - ro), PITCH_RANGE * (rd - ru))
        return gaze if gaze.is_finite() else None

