"""Appearance of a face: a landmark-aligned grey crop and a texture descriptor of it.

    crop = AlignedCrop()                                 # the generic face's frame, 128 x 128 px
    patch = crop.cut(frame_bgr, points_px)               # (128, 128) uint8, pose and size removed
    values = describe(patch)                             # (DIMENSIONS,) float32, HOG (the default)

The 478 face-mesh points discard what the image still shows: creases of a squint, lips pressed
white, a puffed cheek's shading. Facial action unit estimators (OpenFace among them) read those
from a histogram of oriented gradients of the aligned face, minus the same person's neutral; so
does regressor.appearance. The crop is fitted by a 2D similarity on the stable landmarks
(alignment.STABLE_POINTS) onto MediaPipe's canonical face, so head roll, distance and position
drop out and one descriptor bin always covers the same part of the face.

Two descriptors were compared on the same renders (docs/stage1.md, "the appearance channel"):
HOG (OpenCV's HOGDescriptor, 32 px blocks of four 16 px cells, 9 orientations: 1,764 values) and
uniform LBP histograms (8 x 8 cells, 10 codes: 640 values); HOG is kept. HOG is built from
gradients, so it is left-right equivariant up to the bins' reflection: mirror averaging of the
landmarks (the crop's alignment) carries over, and a flipped crop would add nothing.
"""

from __future__ import annotations

import cv2
import numpy as np

from facegraph.plugins.face.alignment import STABLE_POINTS

SIZE = 128          # crop side, pixels: a 5-8 px cell per eye fold at webcam face sizes
MARGIN = 0.06       # of the crop left around the canonical face's bounding box
HOG = cv2.HOGDescriptor((SIZE, SIZE), (32, 32), (16, 16), (16, 16), 9)
DIMENSIONS = int(HOG.getDescriptorSize())
LBP_GRID = 8
LBP_DIMENSIONS = LBP_GRID * LBP_GRID * 10


class AlignedCrop:
    """The similarity from a face's stable landmarks onto a fixed template, and the crop it cuts."""

    def __init__(self, template_xy: np.ndarray | None = None, size: int = SIZE):
        if template_xy is None:
            from facegraph.plugins.face.neutral import generic_neutral

            template_xy = generic_neutral()[:, :2]
        points = np.asarray(template_xy, np.float64)[:468]
        lo, hi = points.min(0), points.max(0)
        scale = size * (1 - 2 * MARGIN) / float(max(hi - lo))
        self.template = (points - (lo + hi) / 2) * scale + size / 2
        self.stable = np.asarray(STABLE_POINTS)
        self.size = size

    def transform(self, points_px: np.ndarray) -> np.ndarray:
        """2x3 matrix taking image pixels to crop pixels (least squares on the stable points)."""
        source = np.asarray(points_px, np.float64)[self.stable, :2]
        target = self.template[self.stable]
        # a similarity as one complex factor: target = a * source + b (Umeyama in 2D)
        s = source[:, 0] + 1j * source[:, 1]
        t = target[:, 0] + 1j * target[:, 1]
        sc, tc = s - s.mean(), t - t.mean()
        spread = float(np.vdot(sc, sc).real)
        if not np.isfinite(spread) or spread < 1e-6:
            raise ValueError("landmarks are degenerate: the stable points have zero spread")
        a = np.vdot(sc, tc) / spread
        b = t.mean() - a * s.mean()
        return np.array([[a.real, -a.imag, b.real], [a.imag, a.real, b.imag]])

    def cut(self, frame: np.ndarray, points_px: np.ndarray) -> np.ndarray:
        """(size, size) uint8 grey crop of the face, aligned; pixels outside the frame repeat the border."""
        # warp first, then make it grey: the crop has a fraction of a frame's pixels
        patch = cv2.warpAffine(frame, self.transform(points_px), (self.size, self.size), flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_REPLICATE)
        if patch.ndim == 2:
            return patch
        return cv2.cvtColor(patch, cv2.COLOR_BGRA2GRAY if patch.shape[2] == 4 else cv2.COLOR_BGR2GRAY)


def describe(patch: np.ndarray) -> np.ndarray:
    """HOG of an aligned crop: (DIMENSIONS,) float32, each 2x2-cell block L2-Hys normalised."""
    return HOG.compute(np.ascontiguousarray(patch)).reshape(-1).astype(np.float32)


def _uniform_codes() -> np.ndarray:
    """Rotation-invariant uniform LBP: 8-bit code -> 0..8 (ones in a uniform pattern), 9 (non-uniform)."""
    table = np.full(256, 9, np.uint8)
    for code in range(256):
        bits = [(code >> k) & 1 for k in range(8)]
        if sum(bits[k] != bits[(k + 1) % 8] for k in range(8)) <= 2:
            table[code] = sum(bits)
    return table


_CODES = _uniform_codes()


def describe_lbp(patch: np.ndarray) -> np.ndarray:
    """The alternative measured against HOG: uniform LBP code histograms on an 8 x 8 grid (640 values)."""
    p = patch.astype(np.int16)
    centre = p[1:-1, 1:-1]
    code = np.zeros(centre.shape, np.uint8)
    for k, (dy, dx) in enumerate(((-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1))):
        code |= ((p[1 + dy:p.shape[0] - 1 + dy, 1 + dx:p.shape[1] - 1 + dx] >= centre).astype(np.uint8) << k)
    labels = _CODES[code]
    cell = labels.shape[0] // LBP_GRID
    out = np.zeros((LBP_GRID, LBP_GRID, 10), np.float32)
    for gy in range(LBP_GRID):
        for gx in range(LBP_GRID):
            block = labels[gy * cell:(gy + 1) * cell, gx * cell:(gx + 1) * cell]
            out[gy, gx] = np.bincount(block.reshape(-1), minlength=10) / block.size
    return out.reshape(-1)
