"""MediaPipe's landmark smoothing in VIDEO mode: a One-Euro filter on every coordinate.

face_landmarks_detector_graph.cc ConfigureLandmarksSmoothingCalculator: min_cutoff 0.05,
beta 80, derivate_cutoff 1. Algorithm as util/filtering/one_euro_filter.cc and
landmarks_smoothing_calculator.cc: landmarks in pixels (x * W, y * H, z * W); the
derivative is scaled by 1 / object scale, the object scale being the mean of the
landmarks' bounding-box width and height in pixels; the frequency comes from the packet
timestamps; a timestamp that does not advance returns the input unfiltered; the filter
is reset when the face is lost.

This is not filter.one_euro's filter (plugins/filters/smoothing.py) on purpose: MediaPipe
takes the speed from the previous *raw* value, not the filtered one, scales it by the
object size, and passes a stale timestamp through; parity with MediaPipe needs exactly that.
"""

from __future__ import annotations

import numpy as np


def _alpha(cutoff, period: float):
    """one_euro_filter.cc GetAlpha: 1 / (1 + tau / te), tau = 1 / (2 pi cutoff), te the sample period."""
    tau = 1.0 / (2.0 * np.pi * np.asarray(cutoff))
    return 1.0 / (1.0 + tau / period)


class OneEuro:
    """One-Euro filter over an array of values (all filtered independently, same timestamps)."""

    def __init__(self, min_cutoff: float = 0.05, beta: float = 80.0, derivate_cutoff: float = 1.0):
        self.min_cutoff, self.beta, self.derivate_cutoff = min_cutoff, beta, derivate_cutoff
        self.reset()

    def reset(self) -> None:
        self._last_t: float | None = None
        self._raw: np.ndarray | None = None
        self._value: np.ndarray | None = None
        self._dvalue: np.ndarray | None = None

    def __call__(self, t: float, values: np.ndarray, value_scale: float = 1.0) -> np.ndarray:
        values = np.asarray(values, np.float64)
        if self._last_t is None or self._raw is None:
            self._last_t, self._raw, self._value = t, values.copy(), values.copy()
            self._dvalue = np.zeros_like(values)
            return values
        if t <= self._last_t:
            return values          # as MediaPipe: unpredictable otherwise, pass through
        period = t - self._last_t
        self._last_t = t
        dvalue = (values - self._raw) * value_scale / period
        self._dvalue = self._dvalue + _alpha(self.derivate_cutoff, period) * (dvalue - self._dvalue)
        cutoff = self.min_cutoff + self.beta * np.abs(self._dvalue)
        a = _alpha(cutoff, period)
        self._value = a * values + (1.0 - a) * self._value
        self._raw = values.copy()
        return self._value.copy()


class LandmarkSmoother:
    """Smooths one face's normalised (N, 3) landmarks for a W x H frame at time `t` (seconds)."""

    def __init__(self):
        self.filter = OneEuro()

    def reset(self) -> None:
        self.filter.reset()

    def __call__(self, t: float, points: np.ndarray, width: int, height: int) -> np.ndarray:
        scale = np.array([width, height, width], np.float64)
        px = points * scale
        span = px[:, :2].max(0) - px[:, :2].min(0)
        object_scale = (span[0] + span[1]) / 2
        if object_scale < 1e-6:
            return points
        return self.filter(t, px, 1.0 / object_scale) / scale
