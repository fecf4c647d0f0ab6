"""BlazeFace SSD anchors and box decoding, as MediaPipe's face detector graph configures them.

Constants: face_detector_graph.cc (ConfigureSsdAnchorsCalculator,
ConfigureTensorsToDetectionsCalculator); algorithms: ssd_anchors_calculator.cc and
tensors_to_detections_calculator.cc. 896 anchors, row-major (y, x, anchor); boxes come out
normalised to the 128x128 tensor.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

INPUT_SIZE = 128
NUM_KEYPOINTS = 6
NUM_COORDS = 16
SCORE_CLIP = 100.0  # score_clipping_thresh


@lru_cache(maxsize=1)
def short_range_anchors() -> np.ndarray:
    """(896, 2) anchor centres [x, y]; fixed_anchor_size=true so every anchor is 1 x 1."""
    return ssd_anchor_centres(num_layers=4, strides=(8, 16, 16, 16), input_size=INPUT_SIZE,
                              min_scale=0.1484375, max_scale=0.75, offset=0.5,
                              aspect_ratios=(1.0,), interpolated_scale_aspect_ratio=1.0)


def ssd_anchor_centres(num_layers: int, strides: tuple[int, ...], input_size: int, min_scale: float,
                       max_scale: float, offset: float, aspect_ratios: tuple[float, ...],
                       interpolated_scale_aspect_ratio: float) -> np.ndarray:
    """SsdAnchorsCalculator (non-multiscale branch, fixed anchor size): anchor centres only.

    Consecutive layers with the same stride share one feature map; each contributes one
    anchor per aspect ratio plus one interpolated anchor, all at the same centre.
    """
    del min_scale, max_scale  # only the sizes depend on them, and fixed_anchor_size ignores sizes
    centres = []
    layer = 0
    while layer < num_layers:
        per_cell = 0
        last = layer
        while last < len(strides) and strides[last] == strides[layer]:
            per_cell += len(aspect_ratios) + (1 if interpolated_scale_aspect_ratio > 0 else 0)
            last += 1
        cells = math.ceil(input_size / strides[layer])
        for y in range(cells):
            for x in range(cells):
                centres.extend([((x + offset) / cells, (y + offset) / cells)] * per_cell)
        layer = last
    return np.array(centres, np.float64)


def decode(raw_boxes: np.ndarray, raw_scores: np.ndarray, min_score: float):
    """Decode the model outputs; returns (scores (K,), boxes (K, 4) xyxy, keypoints (K, 6, 2)).

    Box layout per anchor is XYWH then 6 keypoints (reverse_output_order), all scaled by
    128 and offset by the anchor centre. Decoding runs in float64: sigmoid of the clipped
    ±100 logits overflows float32's exp.
    """
    anchors = short_range_anchors()
    logits = np.clip(raw_scores.reshape(-1).astype(np.float64), -SCORE_CLIP, SCORE_CLIP)
    scores = 1.0 / (1.0 + np.exp(-logits))
    keep = np.flatnonzero(scores >= min_score)
    if keep.size == 0:
        return scores[:0], np.zeros((0, 4)), np.zeros((0, NUM_KEYPOINTS, 2))
    r = raw_boxes.reshape(-1, NUM_COORDS)[keep].astype(np.float64) / INPUT_SIZE
    a = anchors[keep]
    centre = r[:, 0:2] + a
    half = r[:, 2:4] / 2
    boxes = np.concatenate([centre - half, centre + half], axis=1)
    keypoints = r[:, 4:].reshape(-1, NUM_KEYPOINTS, 2) + a[:, None, :]
    return scores[keep], boxes, keypoints
