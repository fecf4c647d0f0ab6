"""regressor.deep3d: Deng et al.'s ResNet-50 3DMM regressor (Deep3DFaceRecon), a user-supplied ONNX export.

Preprocessing as their util/preprocess.py `align_img`: five points (eye centres, nose
tip, mouth corners, taken here from the 478-point mesh) are fitted to their 3D template
by POS (least squares scale s and translation t), the frame is scaled by 102 / s and a
224 x 224 window is cut around t; RGB in [0, 1], NCHW. Output 257 = 80 identity,
64 expression, 80 texture, 3 angles (x, y, z radians, R = Rz Ry Rx), 27 lighting,
3 translation. The scale-and-crop is one cv2.warpAffine (bicubic) instead of PIL's
resize + crop: the same geometry, a slightly different resampling filter.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from facegraph.engine import Field, Schema
from facegraph.values.face import FaceExpression, Pose
from facegraph.engine.inference import load_model

from facegraph.plugins.face.fields import check_onnx_model, threads_field
from facegraph.plugins.face.mediapipe.crops import check_frame, to_rgb_tensor
from facegraph.plugins.face.regressor import VIDEO, FaceInput, Regressor

SET_NAME = "deep3d.exp64"
NAMES = tuple(f"exp_{i:02d}" for i in range(64))
INPUT_SHAPE = (None, 3, 224, 224)
OUTPUT_SHAPE = (None, 257)

# Deep3DFaceRecon_pytorch's 5-point template (load_lm3d on BFM/similarity_Lm3D_all.mat):
# image-left eye, image-right eye, nose tip, image-left / image-right mouth corner.
TEMPLATE_3D = np.array([[-0.31148657, 0.09036078, 0.13377953],
                        [0.30979887, 0.08972035, 0.13179526],
                        [0.0032535, -0.24617933, 0.55244243],
                        [-0.25216928, -0.5813392, 0.22405732],
                        [0.2484662, -0.5812824, 0.22235769]])
# the same five points on MediaPipe's mesh (eye centre = mean of its two corners)
MESH_FIVE = ((33, 133), (362, 263), (1,), (61,), (291,))
TARGET_SIZE = 224
RESCALE = 102.0


def five_points(points: np.ndarray) -> np.ndarray:
    return np.array([points[list(ids), :2].mean(0) for ids in MESH_FIVE])


def pos_fit(image_points: np.ndarray, template: np.ndarray) -> tuple[np.ndarray, float]:
    """POS: least-squares weak perspective; returns (t (2,), s) for image_points (5, 2) in y-up coordinates."""
    n = len(template)
    a = np.zeros((2 * n, 8))
    a[0::2, 0:3] = template
    a[0::2, 3] = 1
    a[1::2, 4:7] = template
    a[1::2, 7] = 1
    k = np.linalg.lstsq(a, image_points.reshape(-1), rcond=None)[0]
    s = (np.linalg.norm(k[0:3]) + np.linalg.norm(k[4:7])) / 2
    return np.array([k[3], k[7]]), float(s)


def alignment_matrix(frame_shape: tuple, points: np.ndarray) -> np.ndarray:
    """2x3 affine from frame pixels to the 224 x 224 aligned crop, for one face's (478, 3) landmarks."""
    h0, w0 = frame_shape[:2]
    lm = five_points(points)
    lm[:, 1] = h0 - 1 - lm[:, 1]               # their landmarks are y-up
    t, s = pos_fit(lm, TEMPLATE_3D)
    s = RESCALE / s
    w, h = int(w0 * s), int(h0 * s)
    left = int(w / 2 - TARGET_SIZE / 2 + (t[0] - w0 / 2) * s)
    up = int(h / 2 - TARGET_SIZE / 2 + (h0 / 2 - t[1]) * s)
    sx, sy = w / w0, h / h0
    # resize to (w, h) with pixel-centre alignment, then shift by (left, up): one affine
    return np.array([[sx, 0, 0.5 * sx - 0.5 - left], [0, sy, 0.5 * sy - 0.5 - up]])


def align(frame: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The 1x3x224x224 float32 RGB [0, 1] input for one face's (478, 3) pixel landmarks."""
    matrix = alignment_matrix(frame.shape, points)
    crop = cv2.warpAffine(frame, matrix, (TARGET_SIZE, TARGET_SIZE), flags=cv2.INTER_CUBIC,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    rgb = to_rgb_tensor(crop).astype(np.float32) / 255.0
    return np.ascontiguousarray(rgb.transpose(2, 0, 1)[None])


def rotation_xyz(angles: np.ndarray) -> np.ndarray:
    """Deep3DFaceRecon's compute_rotation: R = Rz Ry Rx for angles (x, y, z) in radians."""
    x, y, z = (float(a) for a in angles)
    rx = np.array([[1, 0, 0], [0, math.cos(x), -math.sin(x)], [0, math.sin(x), math.cos(x)]])
    ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
    rz = np.array([[math.cos(z), -math.sin(z), 0], [math.sin(z), math.cos(z), 0], [0, 0, 1]])
    return rz @ ry @ rx


class Deep3DRegressor(Regressor):
    """64 expression coefficients + pose per face from Deng et al.'s ResNet-50 (your ONNX export).

    Identity (80), texture (80) and lighting (27) coefficients are in each face's `meta`.
    Pose: yaw = y angle, pitch = x angle, roll = z angle (degrees); translation as the model's.
    """

    name = "deep3d"
    needs = ("frame", "landmarks")
    coefficient_set = SET_NAME
    config_schema = Schema(
        model=Field(str, doc="ONNX export of Deep3DFaceRecon's R-Net: 1x3x224x224 RGB [0, 1] -> 257", file="read"),
        threads=threads_field(),
    )

    @classmethod
    def check_config(cls, config) -> None:
        check_onnx_model(config.model, INPUT_SHAPE, OUTPUT_SHAPE, "a Deep3DFaceRecon (1x3x224x224 -> 257)")

    @classmethod
    def names_for(cls, config) -> tuple[str, ...]:
        return NAMES

    def __init__(self, config, mode=VIDEO, node_id=""):
        super().__init__(config, mode, node_id)
        self.net = load_model(config.model, threads=config.threads, backend="onnx")

    def run(self, face: FaceInput) -> FaceExpression:
        frame = check_frame(face.frame)
        coeffs = np.asarray(self.net.run(align(frame, face.landmarks.points))[0], np.float64).reshape(-1)
        if coeffs.size != 257 or not np.isfinite(coeffs).all():
            raise ValueError(f"{self.config.model}: gave {coeffs.size} values (expected 257 finite ones)")
        angles = coeffs[224:227]
        pose = Pose(rotation_xyz(angles), coeffs[254:257], math.degrees(angles[1]),
                    math.degrees(angles[0]), math.degrees(angles[2]))
        meta = {"identity": coeffs[0:80].astype(np.float32), "texture": coeffs[144:224].astype(np.float32),
                "lighting": coeffs[227:254].astype(np.float32)}
        return FaceExpression(NAMES, coeffs[80:144], pose, face.track_id, meta)
