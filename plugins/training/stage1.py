"""The frozen stage 1 used to build training data: the face pipeline in image mode, then a regressor.

    info = resolve("geometry")                       # any registered regressor (facegraph_regressors hook)
    stage1 = Stage1(info)
    stage1.use_neutral(neutral_render)               # regressors that read offsets from a neutral face
    coefficients = stage1.from_image(frame_bgr)      # (len(info.names),) float32, or None: no face
    coefficients = stage1.from_landmarks(points)     # (478, 3) pixels -> the same (landmark regressors)

The regressor is the very object its graph node runs (plugins/face/regressor.py), with the
same config, so `coefficient_set` and `names` are exactly what the node emits and a mapper
trained here is accepted by mapper.mlp wired after that node. Every training render is an
unrelated still: image mode, detection on every frame, no tracking, no smoothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from facegraph.engine.errors import ConfigError, FacegraphError


@dataclass(frozen=True)
class Stage1Info:
    """A checked stage-1 choice: picklable, so worker processes rebuild the same regressor."""

    short: str                  # e.g. geometry
    coefficient_set: str        # Expression set name, e.g. facegraph.geometry478
    names: tuple[str, ...]
    config: dict = field(default_factory=dict)   # the regressor's config values given

    @property
    def name(self) -> str:
        """The graph node type, e.g. regressor.geometry."""
        return f"regressor.{self.short}"

    def regressor_class(self):
        from facegraph.engine.registry import load_registry

        return load_registry().regressor(self.short)


def resolve(name: str, model: str = "", mean_std: str = "", **config) -> Stage1Info:
    """Check a --regressor value and its config (models exist, shapes fit) without running anything.

    `model` and `mean_std` are the regressor's config fields of those names (the user's ONNX
    export for deep3d / tddfa); `config` sets any other field of the regressor's schema.
    """
    from facegraph.engine.registry import load_registry

    cls = load_registry().regressor(name)
    values = dict(config)
    for key, value in (("model", model), ("mean_std", mean_std)):
        if value:
            values[key] = value
    fields = cls.config_schema.fields
    try:
        if "model" in fields and fields["model"].required and not model:
            raise ConfigError("model", "needs --regressor-model (your ONNX export)")
        if "mean_std" in fields and fields["mean_std"].required and not mean_std:
            raise ConfigError("mean_std", "needs --mean-std (the model's parameter mean/std file)")
        checked = cls.config(**values)
    except ConfigError as exc:
        raise FacegraphError(f"--regressor {cls.name}: {exc.message}") from None
    return Stage1Info(cls.name, cls.set_name(checked), cls.names_for(checked), values)


class Stage1:
    """The frozen stage 1 on one thread: the face mesh in image mode, then the chosen regressor."""

    def __init__(self, info: Stage1Info, model: str = "", mirror: bool = False):
        from facegraph.plugins.face.mediapipe.pipeline import FaceLandmarker
        from facegraph.plugins.face.regressor import IMAGE

        cls = info.regressor_class()
        self.info = info
        self.needs = cls.needs
        self.mirror = mirror
        self.tracker = FaceLandmarker(model, threads=1, tracking=False, pose=False, smoothing=False,
                                      blendshapes=False, mirror=mirror)
        self.regressor = cls(cls.config(**info.config), IMAGE)

    @classmethod
    def create(cls, name: str = "blendshapes", model: str = "", mirror: bool = False, **config) -> "Stage1":
        return cls(resolve(name, **config), model, mirror)

    @property
    def names(self) -> tuple[str, ...]:
        return self.info.names

    @property
    def takes_neutral(self) -> bool:
        """True when the regressor reads offsets from a neutral face (give it with use_neutral)."""
        return type(self.regressor).takes_neutral

    @property
    def reads_landmarks_only(self) -> bool:
        return tuple(self.needs) == ("landmarks",)

    def face_input(self, frame: np.ndarray):
        """The FaceInput of the first face in a BGR image, as the regressor's node would get it; None: no face."""
        from facegraph.values.face import Face, FaceLandmarks
        from facegraph.plugins.face.regressor import FaceInput

        h, w = frame.shape[:2]
        if "landmarks" not in self.needs:
            detections = self.tracker.detector.detect(frame)
            if not detections:
                return None
            d = detections[0]
            scale = np.array([w, h], np.float32)
            face = Face(d.box * np.tile(scale, 2), d.keypoints * scale, d.score)
            return FaceInput(frame, None, face, (w, h))
        faces = self.tracker.process(frame)
        if not faces:
            return None
        points = faces[0].landmarks * np.array([w, h, w], np.float32)  # normalised -> pixels, as the node gets
        return FaceInput(frame if "frame" in self.needs else None,
                         FaceLandmarks(points, faces[0].presence, mirrored=self.mirror), None, (w, h))

    def use_neutral(self, frame: np.ndarray) -> None:
        """The face in `frame` (the rig's neutral render) becomes the regressor's neutral reference."""
        face = self.face_input(frame)
        if face is None:
            raise FacegraphError(f"{self.info.name}: the tracker finds no face on the rig's neutral render "
                                 "(check the rig's framing with `facegraph rig render`)")
        self.regressor.use_neutral(face)

    def from_image(self, frame: np.ndarray) -> np.ndarray | None:
        """Coefficients of the first face in a BGR image, or None when no face is found or read."""
        face = self.face_input(frame)
        return None if face is None else self._run(face)

    def from_landmarks(self, points_px: np.ndarray, size: tuple[int, int] = (256, 256)) -> np.ndarray | None:
        """Coefficients from landmark pixels (478, 2 or 3): the geometric fast path, landmark regressors only."""
        from facegraph.values.face import FaceLandmarks
        from facegraph.plugins.face.regressor import FaceInput

        assert self.reads_landmarks_only, "make_dataset refuses the geometric route for pixel regressors"
        points = np.asarray(points_px, np.float32)
        if points.shape[1] == 2:
            points = np.hstack([points, np.zeros((len(points), 1), np.float32)])
        return self._run(FaceInput(None, FaceLandmarks(points, 1.0, mirrored=self.mirror), None, size))

    def _run(self, face) -> np.ndarray | None:
        try:
            values = np.asarray(self.regressor.run(face).values, np.float32)
        except ValueError:
            return None   # a face the regressor cannot read (degenerate landmarks): counted as no face
        if values.shape != (len(self.names),):
            raise FacegraphError(f"{self.info.name}: gave {values.size} values, expected {len(self.names)}")
        return values
