"""Neutral faces for the geometric stage 1: a generic face, and a running estimate of a performer's.

    generic = generic_neutral()                    # (478, 3), MediaPipe's canonical face
    estimate = NeutralEstimate()
    estimate.add(points_in_canonical_frame)        # every frame of a stream
    estimate.current()                             # (478, 3) median of the window, or None

The generic face is the canonical face model inside MediaPipe's bundle (its geometry
metadata, 468 points), turned into the landmark convention (y down, z away from the
viewer), with the 10 iris points placed at the eye centres. It carries no one's identity,
so offsets from it include the identity too: it is the reference of last resort.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from facegraph.plugins.face.mediapipe import bundle
from facegraph.plugins.face.mediapipe.canonical_face import parse_canonical_face

# eye contours (MediaPipe indices); iris centre 468 belongs to the subject's right eye (33..133)
RIGHT_EYE = (33, 246, 161, 160, 159, 158, 157, 173, 133, 7, 163, 144, 145, 153, 154, 155)
LEFT_EYE = (263, 466, 388, 387, 386, 385, 384, 398, 362, 249, 390, 373, 374, 380, 381, 382)
IRIS_RADIUS = 0.228   # iris radius over eye-corner distance, as the face mesh places its iris rings
# ring order after each centre: +x, -y, -x, +y in image coordinates (the face mesh's own order)
RING = np.array([[1, 0, 0], [0, -1, 0], [-1, 0, 0], [0, 1, 0]], np.float64)


def generic_neutral(model: str = "") -> np.ndarray:
    """(478, 3) a neutral face in landmark axes from the bundle's canonical face (cm units)."""
    canonical = parse_canonical_face(bundle.member(model, bundle.GEOMETRY)).vertices.astype(np.float64)
    points = np.zeros((478, 3))
    points[:468] = canonical * (1.0, -1.0, -1.0)   # canonical: y up, z toward the viewer
    for centre_index, eye, corners in ((468, RIGHT_EYE, (33, 133)), (473, LEFT_EYE, (263, 362))):
        centre = points[list(eye)].mean(0)
        radius = IRIS_RADIUS * np.linalg.norm(points[corners[0]] - points[corners[1]])
        points[centre_index] = centre
        points[centre_index + 1:centre_index + 5] = centre + radius * RING
    return points


class NeutralEstimate:
    """The per-coordinate median of recent faces (in one canonical frame): one face in `stride` is
    kept, the last `window` of those.

    Expressions come and go while each part of the face rests most of the time, so the median
    over some seconds is the resting face: a robust estimate that needs no capture. It is `None`
    until `min_kept` faces were kept, then refreshed every `refresh` kept faces. The defaults
    span the last 600 frames (20 s at 30 fps) with a median of 150 faces (~9 ms, once a second).
    """

    def __init__(self, window: int = 150, stride: int = 4, min_kept: int = 8, refresh: int = 8):
        self.frames: deque[np.ndarray] = deque(maxlen=window)
        self.stride, self.min_kept, self.refresh = stride, min_kept, refresh
        self._current: np.ndarray | None = None
        self._seen = 0
        self._since = 0

    def add(self, points: np.ndarray) -> bool:
        """Offer one face; True when the estimate changed."""
        self._seen += 1
        if (self._seen - 1) % self.stride:
            return False
        self.frames.append(np.asarray(points, np.float32))
        self._since += 1
        if len(self.frames) < self.min_kept or (self._current is not None and self._since < self.refresh):
            return False
        self._current = np.median(np.stack(self.frames), axis=0).astype(np.float64)
        self._since = 0
        return True

    def current(self) -> np.ndarray | None:
        return self._current

    @property
    def count(self) -> int:
        """Faces seen so far."""
        return self._seen
