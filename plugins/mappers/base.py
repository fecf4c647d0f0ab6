"""The mapper node contract: one face's Expression in, the rig's Weights out, every frame.

A mapper picks one face per frame (config `face`: `largest`, `first`, or a track id) and
emits one Weights per input packet. A frame without that face gives Weights with
`face=False` (all zeros), which filter.hold eases from. Subclasses implement
`map_face(face) -> values` and set `self.names` (the output names) in `open`.
The Weights carry the mapped face's head pose and its gaze (from the eyeLook* scores, see
plugins/mappers/gaze.py), so sinks can send them.

"largest" ranks faces by meta["box"] area, else meta["scale"], else nearness of the pose
translation (smallest |z|); with none of these it is the first face.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from facegraph.engine import Field, Input, Node, Output, Schema
from facegraph.engine.errors import ConfigError
from facegraph.values.face import Expression, FaceExpression
from facegraph.values.ports import EXPRESSION, WEIGHTS
from facegraph.values.weights import Weights

from facegraph.plugins.mappers.gaze import GazeReader


def _face_choice(value) -> str | None:
    if isinstance(value, int) or value in ("largest", "first"):
        return None
    return f"expected largest, first or a track id (int), found {value!r}"


FACE_FIELD = Field((str, int), "largest", "which face to map: largest, first, or a track id", check=_face_choice)


def face_size(face: FaceExpression) -> float:
    """A size to rank faces by for `face: largest` (bigger = nearer the camera)."""
    box = face.meta.get("box") if face.meta else None
    if box is not None:
        x0, y0, x1, y1 = (float(v) for v in box)
        return max(0.0, x1 - x0) * max(0.0, y1 - y0)
    scale = face.meta.get("scale") if face.meta else None
    if scale is not None:
        return float(scale)
    if face.pose is not None:
        return 1.0 / (1e-6 + abs(float(face.pose.translation[2])))
    return 0.0


def pick_face(expression: Expression, choice: str | int) -> FaceExpression | None:
    """The face a mapper maps this frame, or None."""
    faces = expression.faces
    if not faces:
        return None
    if choice == "first":
        return faces[0]
    if choice == "largest":
        return max(faces, key=face_size) if len(faces) > 1 else faces[0]
    return next((f for f in faces if f.track_id == choice), None)


class Mapper(Node):
    """Base of mapper nodes (not registered itself)."""

    chainable = True   # a mapping is cheap and never blocks: it may run on the thread of the node before it
    inputs = {"expression": Input(EXPRESSION, "stage-1 coefficients per face")}
    outputs = {"weights": Output(WEIGHTS, "the rig's blendshape weights; face=False on frames without the face")}
    config_schema = Schema(face=FACE_FIELD)

    names: tuple[str, ...] = ()

    def map_face(self, face: FaceExpression) -> np.ndarray:
        raise NotImplementedError

    def current(self) -> tuple[tuple[str, ...], Callable[[FaceExpression], np.ndarray]]:
        """The output names and the function that maps a face, taken together once per frame
        (a mapper that swaps its mapping live returns both from one snapshot)."""
        return self.names, self.map_face

    def process(self, packets):
        expression = packets["expression"].value
        if not isinstance(expression, Expression):
            raise ValueError(f"expected an Expression, found {type(expression).__name__}")
        names, map_face = self.current()
        face = pick_face(expression, self.config.face)
        if face is None:
            return Weights(names, np.zeros(len(names), np.float32), face=False)
        reader = self.__dict__.get("_gaze")
        if reader is None:
            reader = self.__dict__.setdefault("_gaze", GazeReader())
        return Weights(names, map_face(face), pose=face.pose, gaze=reader(face))


def column_index(expected: tuple[str, ...], found: tuple[str, ...], where: str) -> np.ndarray | None:
    """Indices that pick `expected` names out of `found` (None when already identical); ValueError if missing."""
    if found == expected:
        return None
    position = {n: i for i, n in enumerate(found)}
    missing = [n for n in expected if n not in position]
    if missing:
        raise ValueError(f"{where}: the expression lacks coefficient '{missing[0]}' "
                         f"({len(missing)} of {len(expected)} missing)")
    return np.array([position[n] for n in expected])


def check_regressor_field(value: str) -> None:
    if value and not value.replace(".", "").replace("_", "").replace("-", "").isalnum():
        raise ConfigError("regressor", f"expected a coefficient-set name like mediapipe.blendshapes52, found {value!r}")
