"""The mapper node contract: one face's Expression in, the rig's Weights out, every frame.

A mapper picks one face per frame (config `face`: a seat, `largest`, `left` or `right`, that
keeps its performer from frame to frame (seats.py), `first`, or a track id) and emits one
Weights per input packet. A frame without that face gives Weights with
`face=False` (all zeros), which filter.hold eases from. Subclasses implement
`map_face(face) -> values` and set `self.names` (the output names) in `open`.
The Weights carry the mapped face's head pose and its gaze (from the eyeLook* scores, see
plugins/mappers/gaze.py), so sinks can send them.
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
from facegraph.plugins.mappers.seats import SEATS, Seat


def _face_choice(value) -> str | None:
    if isinstance(value, int) or value in ("first", *SEATS):
        return None
    return f"expected largest, left, right, first or a track id (int), found {value!r}"


FACE_FIELD = Field((str, int), "largest", "which face to map: largest, left or right (a seat that keeps its performer "
                                          "across frames and takes them back after a loss), first, or a track id",
                   check=_face_choice)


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
        seat = self.__dict__.get("_seat")
        if seat is None:
            seat = self.__dict__.setdefault("_seat", Seat(self.config.face))
        face = seat.pick(expression)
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
