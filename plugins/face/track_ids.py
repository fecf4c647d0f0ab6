"""Stable track ids for per-frame boxes: greedy IoU matching against the previous frame."""

from __future__ import annotations

import numpy as np

from facegraph.plugins.face.mediapipe.nms import iou_matrix


class TrackIds:
    """`assign(boxes)` returns one id per box; a box overlapping a box of the last frame keeps its id.

    Pairs are matched best IoU first (at least `min_iou`); unmatched boxes get new ids,
    which are never reused. Ids start at 0.
    """

    def __init__(self, min_iou: float = 0.3):
        self.min_iou = min_iou
        self._boxes = np.zeros((0, 4))
        self._ids: list[int] = []
        self._next = 0

    def new_id(self) -> int:
        self._next += 1
        return self._next - 1

    def reserve(self, track_id: int) -> None:
        """Make sure `track_id` (from elsewhere) is never handed out as a new id."""
        self._next = max(self._next, track_id + 1)

    def assign(self, boxes: np.ndarray) -> list[int]:
        boxes = np.asarray(boxes, np.float64).reshape(-1, 4)
        ids: list[int | None] = [None] * len(boxes)
        if len(boxes) and len(self._boxes):
            iou = iou_matrix(boxes, self._boxes)
            for flat in np.argsort(-iou, axis=None, kind="stable"):
                i, j = divmod(int(flat), iou.shape[1])
                if iou[i, j] < self.min_iou:
                    break
                if ids[i] is None and self._ids[j] not in ids:
                    ids[i] = self._ids[j]
        final = [self.new_id() if track_id is None else track_id for track_id in ids]
        self._boxes, self._ids = boxes, final
        return final
