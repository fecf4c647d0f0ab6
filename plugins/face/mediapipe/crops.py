"""Rotated crops into model tensors, and the ROI rectangles MediaPipe derives from faces.

Mirrors ImageToTensorCalculator's OpenCV path (image_to_tensor_converter_opencv.cc,
image_to_tensor_utils.cc): cv2.boxPoints of the rotated rect -> tensor corners,
getPerspectiveTransform + warpPerspective(INTER_LINEAR), optional letterbox (PadRoi),
border zero or replicate, then a linear map of [0, 255] onto the model's value range.
Reusing exactly these cv2 calls is what gives sub-0.05-px parity with MediaPipe.

One difference remains: OpenCV 4.11+ (ours) samples warps in floating point, while the
OpenCV inside MediaPipe's wheel quantises source positions to 1/32 px and blends with
15-bit fixed-point weights. Up to 3 grey levels in ~8 % of pixels change, which the
landmark model shrugs off (0.02 % of the eye distance) but a low-confidence detection does
not (0.59 vs 0.587 score, keypoints 2 px apart on a 6.25x downscale). `fixed_point=True`
reproduces the older sampling: cv2.convertMaps quantises the maps as the old warp did and
cv2.remap blends with the same fixed-point table, at about 2.5x the cost of a warp, so
only the detector's small crop uses it.

Frames arrive in engine order (BGR, or gray / BGRA): the crop is taken from the frame as
it is and only the small tensor is reordered to RGB, which equals converting the whole
frame first (the warp works per channel) at a fraction of the cost for large frames.

Rects are "normalised" as in MediaPipe: centre and size divided by the image width and
height, rotation in radians, clockwise positive in y-down image coordinates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

ROI_SCALE = 1.5                  # RectTransformationCalculator scale_x = scale_y
DETECT_ROTATION_KEYPOINTS = (0, 1)   # BlazeFace: one eye -> the other eye
TRACK_ROTATION_LANDMARKS = (33, 263)  # mesh: outer corner of one eye -> the other's


@dataclass(frozen=True)
class NormRect:
    """mediapipe::NormalizedRect: centre and size over image width/height, rotation (rad)."""

    x_center: float
    y_center: float
    width: float
    height: float
    rotation: float = 0.0

    def to_pixels(self, w: int, h: int) -> tuple[float, float, float, float, float]:
        return (self.x_center * w, self.y_center * h, self.width * w, self.height * h, self.rotation)

    def box(self) -> np.ndarray:
        """Axis-aligned [x0, y0, x1, y1] in normalised units, rotation ignored (as association does)."""
        return np.array([self.x_center - self.width / 2, self.y_center - self.height / 2,
                         self.x_center + self.width / 2, self.y_center + self.height / 2])


def check_frame(frame) -> np.ndarray:
    """The frame as a uint8 array HxW, HxWx1, HxWx3 (BGR) or HxWx4 (BGRA); ValueError otherwise."""
    if not isinstance(frame, np.ndarray):
        raise ValueError(f"expected a Frame (numpy image), found {type(frame).__name__}")
    if frame.dtype != np.uint8:
        raise ValueError(f"expected a uint8 frame, found dtype {frame.dtype}")
    if frame.ndim == 3 and frame.shape[2] == 1:
        frame = frame[:, :, 0]
    if not (frame.ndim == 2 or (frame.ndim == 3 and frame.shape[2] in (3, 4))):
        raise ValueError(f"expected an HxW, HxWx3 or HxWx4 frame, found shape {frame.shape}")
    if frame.shape[0] < 1 or frame.shape[1] < 1:
        raise ValueError(f"empty frame of shape {frame.shape}")
    return frame


def to_rgb_tensor(crop: np.ndarray) -> np.ndarray:
    """HxW gray / HxWx3 BGR / HxWx4 BGRA uint8 crop -> HxWx3 RGB uint8 (cvtColor: far faster than a
    reversed-channel view followed by a float conversion)."""
    if crop.ndim == 2:
        return cv2.cvtColor(crop, cv2.COLOR_GRAY2RGB)
    return cv2.cvtColor(crop, cv2.COLOR_BGRA2RGB if crop.shape[2] == 4 else cv2.COLOR_BGR2RGB)


def fixed_point_warp(frame: np.ndarray, matrix: np.ndarray, size: int, border: int) -> np.ndarray:
    """`cv2.warpPerspective(frame, matrix, (size, size), INTER_LINEAR)` sampled as OpenCV < 4.11 does.

    `matrix` maps a rectangle (it is affine up to rounding), so the inverse's affine part
    gives the source position of every output pixel; convertMaps rounds it to 1/32 px.
    """
    inv = np.linalg.inv(matrix)
    steps = np.arange(size, dtype=np.float64)
    map_x = np.add.outer(inv[0, 1] * steps + inv[0, 2], inv[0, 0] * steps).astype(np.float32)
    map_y = np.add.outer(inv[1, 1] * steps + inv[1, 2], inv[1, 0] * steps).astype(np.float32)
    xy, weights = cv2.convertMaps(map_x, map_y, cv2.CV_16SC2)
    return cv2.remap(frame, xy, weights, cv2.INTER_LINEAR, borderMode=border, borderValue=0)


def image_to_tensor(frame: np.ndarray, roi_px: tuple, size: int, value_range: tuple[float, float],
                    letterbox: bool, border_zero: bool, fixed_point: bool = False) -> tuple[np.ndarray, tuple]:
    """Crop the rotated rect `roi_px` (cx, cy, w, h, rot) into a float32 [1, size, size, 3] RGB tensor.

    With `letterbox` the ROI first grows to the tensor's (square) aspect ratio; with
    `fixed_point` pixels are sampled as MediaPipe's own OpenCV does (see the module notes).
    Returns the tensor and the ROI actually sampled (after letterboxing), in pixels.
    """
    cx, cy, w, h, rot = roi_px
    if letterbox:
        if h > w:
            w = h
        else:
            h = w
    src = cv2.boxPoints(((cx, cy), (w, h), rot * 180.0 / math.pi)).astype(np.float32)
    dst = np.array([[0, size], [0, 0], [size, 0], [size, size]], np.float32)
    matrix = cv2.getPerspectiveTransform(src, dst)
    border = cv2.BORDER_CONSTANT if border_zero else cv2.BORDER_REPLICATE
    if fixed_point:
        crop = fixed_point_warp(frame, matrix, size, border)
    else:
        crop = cv2.warpPerspective(frame, matrix, (size, size), flags=cv2.INTER_LINEAR, borderMode=border,
                                   borderValue=0)
    lo, hi = value_range
    # the zero border is applied before the value map, so padding reads `lo` (as MediaPipe)
    tensor = np.multiply(to_rgb_tensor(crop), np.float32((hi - lo) / 255.0), dtype=np.float32)
    if lo:
        tensor += np.float32(lo)
    return tensor[None], (cx, cy, w, h, rot)


def sub_rect_to_image(roi_px: tuple, img_w: int, img_h: int) -> np.ndarray:
    """2x3 affine from normalised coordinates inside a rotated rect to normalised image coordinates.

    GetRotatedSubRectToRectTransformMatrix (image_to_tensor_utils.cc) without flip, in 2D.
    """
    cx, cy, w, h, rot = roi_px
    c, s = math.cos(rot), math.sin(rot)
    return np.array([
        [w * c / img_w, -h * s / img_w, (-0.5 * w * c + 0.5 * h * s + cx) / img_w],
        [w * s / img_h, h * c / img_h, (-0.5 * h * c - 0.5 * w * s + cy) / img_h]])


def normalize_radians(angle: float) -> float:
    """Wrap to [-pi, pi), as MediaPipe's NormalizeRadians."""
    return angle - 2 * math.pi * math.floor((angle + math.pi) / (2 * math.pi))


def _rotation(a: np.ndarray, b: np.ndarray, img_w: int, img_h: int) -> float:
    # DetectionsToRectsCalculator::ComputeRotation with target angle 0, points in pixels
    return normalize_radians(-math.atan2(-(b[1] - a[1]) * img_h, (b[0] - a[0]) * img_w))


def detection_roi(box: np.ndarray, keypoints: np.ndarray, img_w: int, img_h: int) -> NormRect:
    """Landmark ROI from a detection (normalised xyxy box, (6, 2) keypoints).

    FaceDetectorGraph's EXPANDED_FACE_RECTS: centre = box centre, size = box size x 1.5,
    rotation from keypoint 0 -> 1. No square_long here (only the tracking ROI has it).
    """
    x0, y0, x1, y1 = box
    i, j = DETECT_ROTATION_KEYPOINTS
    return NormRect((x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) * ROI_SCALE, (y1 - y0) * ROI_SCALE,
                    _rotation(keypoints[i], keypoints[j], img_w, img_h))


def landmarks_roi(points: np.ndarray, img_w: int, img_h: int) -> NormRect:
    """Next frame's ROI from normalised landmarks (face_landmarks_detector_graph.cc).

    Bounding box of all landmarks, rotation from landmark 33 -> 263, then scale 1.5 of
    the long side in pixels (square_long).
    """
    x0, y0 = points[:, 0].min(), points[:, 1].min()
    x1, y1 = points[:, 0].max(), points[:, 1].max()
    i, j = TRACK_ROTATION_LANDMARKS
    long_side = max((x1 - x0) * img_w, (y1 - y0) * img_h) * ROI_SCALE
    return NormRect((x0 + x1) / 2, (y0 + y1) / 2, long_side / img_w, long_side / img_h,
                    _rotation(points[i], points[j], img_w, img_h))


def project_from_roi(points: np.ndarray, roi: NormRect, img_w: int, img_h: int) -> np.ndarray:
    """ROI-normalised landmarks -> frame-normalised, through the crop's own sub-rect matrix.

    As LandmarkProjectionCalculator with the ImageToTensor matrix: x, y by the 2x3 affine
    (no clamping of the ROI corner, as pip mediapipe 1.2.3), z by the norm of its first
    column. For ROIs square in pixels x, y equal the NORM_RECT branch; z differs from
    `z * roi.width` by up to 1/cos(roll) on non-square frames, and only the matrix form
    reproduces MediaPipe's VIDEO-mode head pose (0.02 cm instead of 1.5 cm apart).
    """
    m = sub_rect_to_image(roi.to_pixels(img_w, img_h), img_w, img_h)
    out = np.empty_like(points)
    out[:, :2] = points[:, :2] @ m[:, :2].T + m[:, 2]
    out[:, 2] = points[:, 2] * math.hypot(m[0, 0], m[1, 0])
    return out
