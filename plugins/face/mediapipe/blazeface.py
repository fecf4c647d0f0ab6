"""BlazeFace short-range face detection on a whole frame, as MediaPipe's FaceDetectorGraph.

The whole frame is letterboxed into 128x128 (keep_aspect_ratio, zero border, values in
[-1, 1]; sampled in fixed point as MediaPipe's OpenCV: crops.py), decoded over 896 anchors, merged by weighted NMS (IoU 0.5) and projected back.
Detections are normalised to the frame: `box` xyxy over (W, H), `keypoints` (6, 2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from facegraph.engine.inference import Model

from facegraph.plugins.face.mediapipe import anchors
from facegraph.plugins.face.mediapipe.crops import image_to_tensor, sub_rect_to_image
from facegraph.plugins.face.mediapipe.nms import weighted_nms


@dataclass(frozen=True)
class Detection:
    score: float
    box: np.ndarray        # [x0, y0, x1, y1] normalised
    keypoints: np.ndarray  # (6, 2) normalised
    track_id: int | None = None


class BlazeFace:
    """Runs the detector model; `detect(frame)` -> detections best first (at most `max_faces`)."""

    def __init__(self, model: Model, min_score: float = 0.5, nms_threshold: float = 0.5, max_faces: int = 1):
        self.model = model
        self.min_score = min_score
        self.nms_threshold = nms_threshold
        self.max_faces = max_faces

    def detect(self, frame: np.ndarray) -> list[Detection]:
        h, w = frame.shape[:2]
        tensor, roi = image_to_tensor(frame, (w / 2, h / 2, w, h, 0.0), anchors.INPUT_SIZE,
                                      (-1.0, 1.0), letterbox=True, border_zero=True, fixed_point=True)
        raw_boxes, raw_scores = self.model.run(tensor)[:2]
        scores, boxes, keypoints = anchors.decode(raw_boxes, raw_scores, self.min_score)
        if scores.size == 0:
            return []
        # DetectionProjectionCalculator: tensor-normalised -> frame-normalised; box = bounds of its corners
        m = sub_rect_to_image(roi, w, h)
        out = []
        for score, box, kps in weighted_nms(scores, boxes, keypoints, self.nms_threshold)[:self.max_faces]:
            corners = np.array([[box[0], box[1]], [box[2], box[1]], [box[2], box[3]], [box[0], box[3]]])
            projected = corners @ m[:, :2].T + m[:, 2]
            out.append(Detection(score, np.concatenate([projected.min(0), projected.max(0)]),
                                 kps @ m[:, :2].T + m[:, 2]))
        return out
