"""Weighted non-maximum suppression, as MediaPipe's NonMaxSuppressionCalculator (WEIGHTED, IoU).

Sort by score; each cluster is every remaining box whose IoU with the top box exceeds the
threshold (the top box included); the output keeps the top score and the score-weighted
mean of the box corners and keypoints. FaceLandmarker leaves the threshold at the
face_detector_graph_options.proto default, 0.5.
"""

from __future__ import annotations

import numpy as np


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of every xyxy box in `a` (N, 4) with every box in `b` (M, 4)."""
    x0 = np.maximum(a[:, None, 0], b[None, :, 0])
    y0 = np.maximum(a[:, None, 1], b[None, :, 1])
    x1 = np.minimum(a[:, None, 2], b[None, :, 2])
    y1 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(x1 - x0, 0, None) * np.clip(y1 - y0, 0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    return np.where(union > 0, inter / np.maximum(union, 1e-12), 0.0)


def weighted_nms(scores: np.ndarray, boxes: np.ndarray, keypoints: np.ndarray, threshold: float = 0.5):
    """Returns a list of (score, box xyxy, keypoints) clusters, best first."""
    remaining = np.argsort(-scores, kind="stable")
    out = []
    while remaining.size:
        top = remaining[0]
        iou = iou_matrix(boxes[top:top + 1], boxes[remaining])[0]
        members = remaining[iou > threshold]
        if members.size == 0:  # degenerate (zero-area) top box: keep it alone
            members = remaining[:1]
        w = scores[members]
        box = (boxes[members] * w[:, None]).sum(0) / w.sum()
        kps = (keypoints[members] * w[:, None, None]).sum(0) / w.sum()
        out.append((float(scores[top]), box, kps))
        remaining = remaining[~np.isin(remaining, members)]
    return out
