"""MediaPipe's blendshape model: 146 of the 478 landmarks (pixels) -> 52 ARKit-style scores.

face_blendshapes_graph.cc: the subset below, in this order, x * image width and y * image
height (full-frame pixels, z unused), tensor [1, 146, 2]; the model normalises its input
itself and its 52 outputs are already in [0, 1] (used as-is).
"""

from __future__ import annotations

import numpy as np

from facegraph.engine.inference import Model
from facegraph.values.arkit import NAMES, SET_NAME  # noqa: F401  (the model's output order and set name)


LANDMARK_SUBSET = np.array([
    0, 1, 4, 5, 6, 7, 8, 10, 13, 14, 17, 21, 33, 37, 39, 40, 46, 52, 53, 54, 55, 58,
    61, 63, 65, 66, 67, 70, 78, 80, 81, 82, 84, 87, 88, 91, 93, 95, 103, 105, 107, 109,
    127, 132, 133, 136, 144, 145, 146, 148, 149, 150, 152, 153, 154, 155, 157, 158, 159,
    160, 161, 162, 163, 168, 172, 173, 176, 178, 181, 185, 191, 195, 197, 234, 246, 249,
    251, 263, 267, 269, 270, 276, 282, 283, 284, 285, 288, 291, 293, 295, 296, 297, 300,
    308, 310, 311, 312, 314, 317, 318, 321, 323, 324, 332, 334, 336, 338, 356, 361, 362,
    365, 373, 374, 375, 377, 378, 379, 380, 381, 382, 384, 385, 386, 387, 388, 389, 390,
    397, 398, 400, 402, 405, 409, 415, 454, 466, 468, 469, 470, 471, 472, 473, 474, 475,
    476, 477])


assert LANDMARK_SUBSET.size == 146 and len(NAMES) == 52


class Blendshapes:
    """`scores(points_px)`: (478, >=2) landmarks in frame pixels -> (52,) float32."""

    def __init__(self, model: Model):
        self.model = model

    def scores(self, points_px: np.ndarray) -> np.ndarray:
        subset = np.asarray(points_px, np.float32)[LANDMARK_SUBSET, :2]
        return np.asarray(self.model.run(subset[None])[0], np.float32).reshape(-1)
