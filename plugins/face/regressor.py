"""Stage 1 as one object per regressor, shared by its graph node, `rig train` and the Python API.

    regressor = BlendshapesRegressor(BlendshapesRegressor.config())   # config: the node's schema
    face = regressor.run(FaceInput(frame, landmarks=points_px))       # -> FaceExpression

The engine knows regressors only as classes with a `name` and a `node_type()` (engine/registry.py),
so this base, the face family's public API for third-party stage 1s, lives here. A regressor
class declares what it reads (`needs`: landmarks, frame, faces), its coefficient set and names,
and its config schema; `node_type()` (`regressor_node(cls)`) makes the graph node `regressor.<name>`, and `stage1.Stage1` runs the same object on training renders.
Register a third-party regressor with the `facegraph_regressors` hook: it then appears as a
node type and as a `rig train --regressor` choice. Modelled on MediaPipe Tasks: options
(the config), a result per face, and a running mode (IMAGE: every input is an unrelated
still, VIDEO: a stream in which state such as a neutral estimate may carry over).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from types import SimpleNamespace
from typing import ClassVar

import numpy as np

from facegraph.engine.config import Schema
from facegraph.values.face import Expression, Face, FaceExpression, FaceLandmarks
from facegraph.engine.node import Input, Node, Output
from facegraph.engine.ports import FRAME
from facegraph.values.ports import EXPRESSION, FACES, LANDMARK_SET, LANDMARKS

NEEDS = ("frame", "landmarks", "faces")
IMAGE, VIDEO = "image", "video"


@dataclass(frozen=True)
class FaceInput:
    """One face as a regressor reads it: the frame (BGR), its landmarks (pixels) or its detection box."""

    frame: np.ndarray | None = None
    landmarks: FaceLandmarks | None = None
    detection: Face | None = None
    image_size: tuple[int, int] = (0, 0)   # (width, height)

    @property
    def box(self) -> tuple[float, float, float, float] | None:
        """[x0, y0, x1, y1] in pixels: the detection's box, else the landmarks' bounding box."""
        if self.detection is not None:
            return tuple(self.detection.box.tolist())
        if self.landmarks is not None and len(self.landmarks.points):
            points = self.landmarks.points
            return (float(points[:, 0].min()), float(points[:, 1].min()),
                    float(points[:, 0].max()), float(points[:, 1].max()))
        return None

    @property
    def track_id(self) -> int:
        item = self.landmarks if self.landmarks is not None else self.detection
        return item.track_id if item is not None else 0


class Regressor:
    """Base of stage-1 regressors: one face in, one FaceExpression out.

    Subclasses set `name` (node type `regressor.<name>`), `needs`, `coefficient_set`,
    `config_schema`, and implement `__init__(config, mode)` (load models) and `run(face)`.
    `run` raises ValueError for a face it cannot read (NaN, degenerate): the node counts it.
    """

    name: ClassVar[str] = ""
    needs: ClassVar[tuple[str, ...]] = ("landmarks",)
    coefficient_set: ClassVar[str] = ""
    config_schema: ClassVar[Schema] = Schema()
    # offsets from a neutral face: Stage1 gives the rig's neutral render through use_neutral()
    takes_neutral: ClassVar[bool] = False

    def __init__(self, config: SimpleNamespace, mode: str = VIDEO, node_id: str = ""):
        self.config = config
        self.mode = mode
        self.node_id = node_id

    @classmethod
    def config(cls, **values) -> SimpleNamespace:
        """A validated config from keyword values (defaults for the rest); ConfigError on mistakes."""
        config = cls.config_schema.validate(values)
        cls.check_config(config)
        return config

    @classmethod
    def check_config(cls, config: SimpleNamespace) -> None:
        """Extra checks beyond the schema (files exist, model shapes); raise ConfigError."""

    @classmethod
    def set_name(cls, config: SimpleNamespace) -> str:
        """The coefficient set for this config (a config may add coefficients)."""
        return cls.coefficient_set

    @classmethod
    def names_for(cls, config: SimpleNamespace) -> tuple[str, ...]:
        raise NotImplementedError

    @property
    def names(self) -> tuple[str, ...]:
        return self.names_for(self.config)

    def run(self, face: FaceInput) -> FaceExpression:
        raise NotImplementedError

    def use_neutral(self, face: FaceInput) -> None:
        """Take this face as the neutral reference (only for `takes_neutral` regressors)."""
        raise NotImplementedError(f"{type(self).__name__} takes no neutral reference")

    def close(self) -> None:
        """Release models and listeners."""

    @classmethod
    def node_type(cls) -> type[Node]:
        """The graph node `regressor.<name>` of this regressor (what the registry registers)."""
        return regressor_node(cls)


def faces_of(regressor_cls: type[Regressor], packets: dict) -> tuple[list[FaceInput], tuple[int, int] | None]:
    """The FaceInputs of one frame's joined packets, and the image size."""
    frame = packets["frame"].value if "frame" in packets else None
    if "landmarks" in regressor_cls.needs:
        value = packets["landmarks"].value
        return [FaceInput(frame, f, None, value.image_size) for f in value.faces], value.image_size
    value = packets["faces"].value
    return [FaceInput(frame, None, f, value.image_size) for f in value.faces], value.image_size


def with_box(expression: FaceExpression, face: FaceInput) -> FaceExpression:
    """The face's image box in meta["box"] (where it is in the frame: mapper seats, `face: largest`),
    unless the regressor put one there."""
    if "box" in expression.meta:
        return expression
    box = face.box
    if box is None:
        return expression
    return dataclasses.replace(expression, meta={**expression.meta, "box": box})


def regressor_node(regressor_cls: type[Regressor]) -> type[Node]:
    """The graph node `regressor.<name>` that runs `regressor_cls` on every face of every frame."""
    docs = {"frame": "image: BGR, gray or BGRA uint8",
            "landmarks": "478-point landmarks (landmarks.facemesh)",
            "faces": "face boxes (detector.blazeface)"}
    types = {"frame": FRAME, "landmarks": LANDMARKS.of(LANDMARK_SET), "faces": FACES}
    unknown = set(regressor_cls.needs) - set(NEEDS)
    if unknown or not regressor_cls.needs:
        raise TypeError(f"{regressor_cls.__name__}.needs: expected some of {', '.join(NEEDS)}, "
                        f"found {regressor_cls.needs}")

    class RegressorNode(Node):
        regressor = regressor_cls
        type_name = f"regressor.{regressor_cls.name}"
        inputs = {need: Input(types[need], docs[need]) for need in regressor_cls.needs}
        outputs = {"expression": Output(EXPRESSION.of(regressor_cls.coefficient_set),
                                        f"{regressor_cls.coefficient_set} coefficients + pose per face")}
        config_schema = regressor_cls.config_schema

        @classmethod
        def check_config(cls, config) -> None:
            regressor_cls.check_config(config)

        @classmethod
        def output_types(cls, config):
            return {"expression": EXPRESSION.of(regressor_cls.set_name(config))}

        def open(self, ctx):
            super().open(ctx)
            self.model = regressor_cls(self.config, getattr(ctx, "running_mode", VIDEO), self.id)

        def process(self, packets):
            inputs, size = faces_of(regressor_cls, packets)
            faces = tuple(with_box(self.model.run(face), face) for face in inputs)
            return Expression(faces, regressor_cls.set_name(self.config), size)

        def close(self) -> None:
            model = getattr(self, "model", None)
            if model is not None:
                model.close()

    RegressorNode.__name__ = RegressorNode.__qualname__ = f"{regressor_cls.__name__}Node"
    RegressorNode.__doc__ = regressor_cls.__doc__
    RegressorNode.__module__ = regressor_cls.__module__
    return RegressorNode
