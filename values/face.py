"""Per-frame face values: detections, landmarks and expressions, each a list of faces.

An empty `faces` tuple means no face was found in that frame: downstream nodes hold or
ease, they never raise. Arrays are float32 and read-only once inside a value.
Coordinates are image pixels of the source frame (x right, y down, z toward the viewer
scaled like x, as MediaPipe's landmarks are).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np


def frozen_array(values: Any, shape_tail: tuple[int, ...] | None = None, name: str = "array") -> np.ndarray:
    """A read-only float32 copy of `values`, optionally checking trailing dimensions."""
    array = np.array(values, dtype=np.float32)
    if shape_tail is not None and array.shape[-len(shape_tail):] != shape_tail:
        raise ValueError(f"{name}: expected shape (..., {', '.join(map(str, shape_tail))}), found {array.shape}")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, slots=True)
class Face:
    """One detection: `box` [x0, y0, x1, y1], `keypoints` (6, 2), `score` in [0, 1], `track_id`.

    MediaPipe's BlazeFace keypoint order: right eye, left eye, nose tip, mouth centre,
    right ear tragion, left ear tragion (the subject's right and left).
    """

    box: np.ndarray
    keypoints: np.ndarray
    score: float
    track_id: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "box", frozen_array(self.box, (4,), "box"))
        object.__setattr__(self, "keypoints", frozen_array(self.keypoints, (2,), "keypoints"))

    @property
    def area(self) -> float:
        x0, y0, x1, y1 = self.box.tolist()
        return max(0.0, x1 - x0) * max(0.0, y1 - y0)

    def to_json(self) -> dict:
        return {"track_id": self.track_id, "score": float(self.score), "box": self.box.tolist(),
                "keypoints": self.keypoints.tolist()}


@dataclass(frozen=True, slots=True)
class Faces:
    """The detections of one frame; `image_size` is (width, height) of that frame."""

    faces: tuple[Face, ...]
    image_size: tuple[int, int]

    def to_json(self) -> dict:
        return {"faces": [f.to_json() for f in self.faces]}


@dataclass(frozen=True, slots=True)
class FaceLandmarks:
    """One face's landmarks: `points` (N, 3) in pixels, `presence` in [0, 1], `track_id`.

    `mirrored`: the face mesh averaged its reading with that of the crop flipped left-right
    (landmarks.facemesh `mirror: true`); a mapper trained on such readings says so.
    """

    points: np.ndarray
    presence: float
    track_id: int = 0
    mirrored: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "points", frozen_array(self.points, (3,), "points"))

    def to_json(self) -> dict:
        return {"track_id": self.track_id, "presence": float(self.presence), "mirrored": self.mirrored,
                "points": self.points.tolist()}


@dataclass(frozen=True, slots=True)
class Landmarks:
    """The landmarks of every tracked face in one frame."""

    faces: tuple[FaceLandmarks, ...]
    image_size: tuple[int, int]

    def to_json(self) -> dict:
        return {"faces": [f.to_json() for f in self.faces]}


@dataclass(frozen=True, slots=True)
class Pose:
    """Head pose: `rotation` 3x3 and `translation` (3,) of the face in camera space,
    with yaw/pitch/roll in degrees (yaw: turning left/right, pitch: nodding, roll: tilting)."""

    rotation: np.ndarray
    translation: np.ndarray
    yaw: float
    pitch: float
    roll: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "rotation", frozen_array(self.rotation, (3, 3), "rotation"))
        object.__setattr__(self, "translation", frozen_array(self.translation, (3,), "translation"))

    def to_json(self) -> dict:
        return {"yaw": float(self.yaw), "pitch": float(self.pitch), "roll": float(self.roll),
                "translation": self.translation.tolist()}


@dataclass(frozen=True, slots=True)
class Gaze:
    """Per-eye gaze in degrees, the head's axes and signs: yaw > 0 looks toward the subject's left
    (as a positive head yaw turns), pitch > 0 looks down (as a positive head pitch nods)."""

    left_yaw: float
    left_pitch: float
    right_yaw: float
    right_pitch: float

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.left_yaw, self.left_pitch, self.right_yaw, self.right_pitch)

    def is_finite(self) -> bool:
        return all(math.isfinite(v) for v in self.as_tuple())

    def scaled(self, amount: float) -> "Gaze":
        return Gaze(*(v * amount for v in self.as_tuple()))

    def to_json(self) -> dict:
        return dict(zip(("left_yaw", "left_pitch", "right_yaw", "right_pitch"), map(float, self.as_tuple())))


@dataclass(frozen=True, slots=True)
class FaceExpression:
    """One face's expression: ordered coefficient `names` and float32 `values`, optional `pose`.

    `meta` carries extras a regressor may provide (e.g. identity coefficients).
    """

    names: tuple[str, ...]
    values: np.ndarray
    pose: Pose | None = None
    track_id: int = 0
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        values = frozen_array(self.values, name="values")
        if values.shape != (len(self.names),):
            raise ValueError(f"FaceExpression: {len(self.names)} names but values of shape {values.shape}")
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "values", values)

    def as_dict(self) -> dict[str, float]:
        return dict(zip(self.names, self.values.tolist()))

    def to_json(self) -> dict:
        data: dict[str, Any] = {"track_id": self.track_id, "values": self.as_dict()}
        data["pose"] = self.pose.to_json() if self.pose is not None else None
        return data


@dataclass(frozen=True, slots=True)
class Expression:
    """The expressions of every face in one frame; `regressor` names the coefficient set."""

    faces: tuple[FaceExpression, ...]
    regressor: str = ""
    image_size: tuple[int, int] | None = None

    def to_json(self) -> dict:
        return {"faces": [f.to_json() for f in self.faces]}
