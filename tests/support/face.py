"""Shared helpers of the face tests: the sample portrait and synthetic frames made from it.

The model comes through the model store (installed on first use, as a user's graph would);
tests that need it are fast (a few inference calls each).
"""

from __future__ import annotations

import functools
from pathlib import Path

import cv2
import numpy as np
import onnx
from onnx import TensorProto, helper

from tests.support import REPO

PORTRAIT = REPO / "graphs" / "media" / "astronaut.jpg"


@functools.cache
def model_ready() -> Path:
    from facegraph.engine import models
    from facegraph.plugins.face.mediapipe.bundle import MODEL_NAME

    return models.ensure(MODEL_NAME)


def portrait() -> np.ndarray:
    """The 512x512 BGR sample portrait (read-only)."""
    image = cv2.imread(str(PORTRAIT))
    assert image is not None, PORTRAIT
    image.setflags(write=False)
    return image


def webcam_spec(name: str, repeat: int, image: Path = PORTRAIT, fps: float = 30):
    """The spec of graphs/`name` with its camera (node `cam`) swapped for `image` (the sample portrait), shown
    `repeat` times at `fps`: a webcam graph run without a webcam."""
    from facegraph.engine.spec import load_spec

    spec = load_spec(REPO / "graphs" / name)
    cam = spec.node("cam")
    assert cam.type == "source.camera"
    cam.type, cam.config = "source.image", {"path": str(image), "fps": fps, "repeat": repeat}
    return spec


def on_canvas(image: np.ndarray, size: tuple[int, int], offset: tuple[int, int], grey: int = 90) -> np.ndarray:
    """`image` pasted on a grey canvas of (width, height) at offset (x, y), clipped."""
    w, h = size
    canvas = np.full((h, w, 3), grey, np.uint8)
    x, y = offset
    ih, iw = image.shape[:2]
    x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + iw, w), min(y + ih, h)
    canvas[y0:y1, x0:x1] = image[y0 - y:y1 - y, x0 - x:x1 - x]
    return canvas


def two_faces(shift: int = 0) -> np.ndarray:
    """Two head crops of the portrait side by side on a 560x300 canvas; `shift` (-20..20 px) moves both."""
    head = portrait()[20:300, 90:330]                  # 240x280, the face fills most of it
    canvas = np.full((300, 560, 3), 90, np.uint8)
    canvas[10:290, 20 + shift:260 + shift] = head
    canvas[10:290, 300 + shift:540 + shift] = head
    return canvas


def rotate(image: np.ndarray, degrees: float) -> np.ndarray:
    h, w = image.shape[:2]
    m = cv2.getRotationMatrix2D((w / 2, h / 2), degrees, 1.0)
    return cv2.warpAffine(image, m, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)


def write_clip(path: Path, frames: list[np.ndarray], fps: float = 30.0) -> Path:
    height, width = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (width, height))
    assert writer.isOpened()
    for frame in frames:
        writer.write(frame)
    writer.release()
    return path


def inter_ocular(points: np.ndarray) -> float:
    """Distance between the iris centres (landmarks 468 and 473), in the points' units."""
    return float(np.linalg.norm(points[468, :2] - points[473, :2]))


def stand_in(path, size, outputs, weight=None, bias=None, seed=0):
    """x [N, 3, size, size] -> mean over pixels -> Gemm -> [N, outputs]."""
    rng = np.random.default_rng(seed)
    w = rng.normal(size=(3, outputs)).astype(np.float32) if weight is None else weight
    b = rng.normal(size=outputs).astype(np.float32) if bias is None else np.asarray(bias, np.float32)
    graph = helper.make_graph(
        [helper.make_node("GlobalAveragePool", ["x"], ["p"]), helper.make_node("Flatten", ["p"], ["f"]),
         helper.make_node("Gemm", ["f", "w", "b"], ["y"])],
        "stand_in", [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N", 3, size, size])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["N", outputs])],
        [helper.make_tensor("w", TensorProto.FLOAT, w.shape, w.ravel()),
         helper.make_tensor("b", TensorProto.FLOAT, b.shape, b.ravel())])
    m = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    m.ir_version = 8
    onnx.save(m, str(path))
    return str(path)
