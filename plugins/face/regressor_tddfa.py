"""regressor.tddfa: 3DDFA_V2 (Guo et al.) 3DMM regressor, a user-supplied ONNX export.

Preprocessing as 3DDFA_V2's TDDFA.__call__ with a detector box: roi from the box
(parse_roi_box_from_bbox: centre moved down 0.14 of the size, side 1.58 x the mean box
side), crop with zero padding, resize to 120 x 120 (bilinear), channels kept in BGR
order as their cv2 pipeline does, (x - 127.5) / 128, NCHW. Output 62 parameters,
de-normalised with the model's mean/std: 12 pose (3x4 [sR | t]), 40 shape, 10 expression.

The mean/std file: 3DDFA_V2 ships it as a pickle, which facegraph never loads; convert
it once to .npz (`np.savez("mean_std.npz", mean=d["mean"], std=d["std"])`) or to JSON
{"mean": [...62], "std": [...62]}.
"""

from __future__ import annotations

import json
import math
import os

import cv2
import numpy as np

from facegraph.engine import ConfigError, Field, NodeError, Schema
from facegraph.values.face import FaceExpression, Pose
from facegraph.engine.inference import load_model

from facegraph.plugins.face.fields import check_onnx_model, threads_field
from facegraph.plugins.face.mediapipe.crops import check_frame
from facegraph.plugins.face.regressor import VIDEO, FaceInput, Regressor

SET_NAME = "tddfa.exp10"
NAMES = tuple(f"exp_{i:02d}" for i in range(10))
INPUT_SHAPE = (None, 3, 120, 120)
OUTPUT_SHAPE = (None, 62)
SIZE = 120


def roi_from_box(box: np.ndarray) -> np.ndarray:
    """parse_roi_box_from_bbox: [x0, y0, x1, y1] of the square crop for a face box."""
    x0, y0, x1, y1 = (float(v) for v in box)
    old = (x1 - x0 + y1 - y0) / 2
    cx, cy = x1 - (x1 - x0) / 2, y1 - (y1 - y0) / 2 + old * 0.14
    size = int(old * 1.58)
    return np.array([cx - size / 2, cy - size / 2, cx + size / 2, cy + size / 2])


def crop_input(frame: np.ndarray, roi: np.ndarray) -> np.ndarray:
    """The 1x3x120x120 float32 input: integer crop with zero padding (their crop_img), resized."""
    h, w = frame.shape[:2]
    sx, sy, ex, ey = (int(round(v)) for v in roi)
    dh, dw = ey - sy, ex - sx
    if dh <= 0 or dw <= 0:
        raise ValueError(f"face box too small to crop: {roi.tolist()}")
    crop = np.zeros((dh, dw) + frame.shape[2:], np.uint8)
    fx0, fy0, fx1, fy1 = max(sx, 0), max(sy, 0), min(ex, w), min(ey, h)
    if fx1 > fx0 and fy1 > fy0:
        crop[fy0 - sy:fy1 - sy, fx0 - sx:fx1 - sx] = frame[fy0:fy1, fx0:fx1]
    # only the face's crop changes colour layout, not the whole frame (their model reads BGR)
    if crop.ndim == 2:
        crop = cv2.cvtColor(crop, cv2.COLOR_GRAY2BGR)
    elif crop.shape[2] == 4:
        crop = cv2.cvtColor(crop, cv2.COLOR_BGRA2BGR)
    crop = cv2.resize(crop, (SIZE, SIZE), interpolation=cv2.INTER_LINEAR)
    return ((crop.astype(np.float32).transpose(2, 0, 1)[None] - 127.5) / 128.0).astype(np.float32)


def pose_from_params(p: np.ndarray) -> tuple[Pose, float]:
    """3DDFA_V2's P2sRt + matrix2angle: (Pose with yaw/pitch/roll degrees, scale)."""
    m = p[:12].reshape(3, 4)
    r1, r2 = m[0, :3], m[1, :3]
    scale = (np.linalg.norm(r1) + np.linalg.norm(r2)) / 2
    r1, r2 = r1 / np.linalg.norm(r1), r2 / np.linalg.norm(r2)
    rotation = np.stack([r1, r2, np.cross(r1, r2)])
    if rotation[2, 0] > 0.998:
        yaw, pitch = math.pi / 2, math.atan2(-rotation[0, 1], -rotation[0, 2])
        roll = 0.0
    elif rotation[2, 0] < -0.998:
        yaw, pitch = -math.pi / 2, math.atan2(rotation[0, 1], rotation[0, 2])
        roll = 0.0
    else:
        yaw = math.asin(rotation[2, 0])
        c = math.cos(yaw)
        pitch = math.atan2(rotation[2, 1] / c, rotation[2, 2] / c)
        roll = math.atan2(rotation[1, 0] / c, rotation[0, 0] / c)
    return Pose(rotation, m[:, 3], math.degrees(yaw), math.degrees(pitch), math.degrees(roll)), float(scale)


def load_mean_std(path: str) -> tuple[np.ndarray, np.ndarray]:
    """(mean, std) of 62 values each from .npz or .json; ConfigError otherwise."""
    if not os.path.isfile(path):
        raise ConfigError("mean_std", f"no such file {path}")
    try:
        if path.endswith(".json"):
            with open(path, encoding="utf-8") as file:
                data = json.load(file)
        elif path.endswith(".npz"):
            with np.load(path, allow_pickle=False) as npz:
                data = {k: npz[k] for k in npz.files}
        else:
            raise ConfigError("mean_std", f"expected a .npz or .json file, found {path} "
                                          "(convert 3DDFA_V2's pickle once; see `facegraph describe regressor.tddfa`)")
        mean = np.asarray(data["mean"], np.float64).reshape(-1)
        std = np.asarray(data["std"], np.float64).reshape(-1)
    except (KeyError, ValueError, OSError) as exc:
        raise ConfigError("mean_std", f"{path}: expected 'mean' and 'std' arrays: {exc}") from None
    if mean.shape != (62,) or std.shape != (62,):
        raise ConfigError("mean_std", f"{path}: expected 62 means and stds, found {mean.size} and {std.size}")
    return mean, std


class TddfaRegressor(Regressor):
    """10 expression coefficients + pose per face from 3DDFA_V2 (your ONNX export and mean/std file).

    Shape (40) coefficients and the pose scale are in each face's `meta`.
    """

    name = "tddfa"
    needs = ("frame", "faces")
    coefficient_set = SET_NAME
    config_schema = Schema(
        model=Field(str, doc="ONNX export of 3DDFA_V2: 1x3x120x120 -> 62 parameters", file="read"),
        mean_std=Field(str, doc="the model's parameter mean/std, .npz or .json (62 each)", file="read"),
        threads=threads_field(),
    )

    @classmethod
    def check_config(cls, config) -> None:
        check_onnx_model(config.model, INPUT_SHAPE, OUTPUT_SHAPE, "a 3DDFA_V2 (1x3x120x120 -> 62)")
        load_mean_std(config.mean_std)

    @classmethod
    def names_for(cls, config) -> tuple[str, ...]:
        return NAMES

    def __init__(self, config, mode=VIDEO, node_id=""):
        super().__init__(config, mode, node_id)
        try:
            self.mean, self.std = load_mean_std(config.mean_std)
        except ConfigError as exc:
            raise NodeError(str(exc)) from None
        self.net = load_model(config.model, threads=config.threads, backend="onnx")

    def run(self, face: FaceInput) -> FaceExpression:
        frame = check_frame(face.frame)
        raw = np.asarray(self.net.run(crop_input(frame, roi_from_box(face.detection.box)))[0], np.float64).reshape(-1)
        if raw.size != 62 or not np.isfinite(raw).all():
            raise ValueError(f"{self.config.model}: gave {raw.size} values (expected 62 finite ones)")
        params = raw * self.std + self.mean
        pose, scale = pose_from_params(params)
        meta = {"shape": params[12:52].astype(np.float32), "scale": scale}
        return FaceExpression(NAMES, params[52:62], pose, face.track_id, meta)
