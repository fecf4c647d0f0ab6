"""Weights: ordered blendshape (or any channel) names with float32 values, the mappers' output."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from facegraph.values.face import Gaze, Pose


@dataclass(frozen=True, slots=True)
class Weights:
    """Ordered blendshape names with float32 values.

    `face` is False when a mapper had no face to map (the hold filter eases then);
    `values` is read-only so a packet shared by two consumers cannot be altered.
    `pose` and `gaze` are the head pose and eye gaze of the face the weights were mapped
    from (None: not known, or no face); filters keep them, sinks that speak a pose send them.
    """

    names: tuple[str, ...]
    values: np.ndarray
    face: bool = True
    meta: Mapping[str, Any] = field(default_factory=dict)
    pose: Pose | None = None
    gaze: Gaze | None = None

    def __post_init__(self) -> None:
        values = self.values
        if (type(values) is np.ndarray and values.dtype == np.float32 and not values.flags.writeable
                and values.ndim == 1 and values.shape[0] == len(self.names) and type(self.names) is tuple):
            return  # already a read-only float32 vector: the hot path of fast sources
        values = np.asarray(values, dtype=np.float32)
        if values.ndim != 1 or values.shape[0] != len(self.names):
            raise ValueError(f"Weights: {len(self.names)} names but values of shape {values.shape}")
        if values.flags.writeable:
            values = values.copy()
            values.setflags(write=False)
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "values", values)

    @classmethod
    def from_dict(cls, mapping: Mapping[str, float], face: bool = True) -> "Weights":
        """Weights from {name: value}, in the mapping's order."""
        return cls(tuple(mapping), np.fromiter(mapping.values(), np.float32, len(mapping)), face)

    def as_dict(self) -> dict[str, float]:
        """{name: value} with plain floats."""
        return dict(zip(self.names, self.values.tolist()))

    def replace(self, values: Sequence[float] | np.ndarray, face: bool | None = None) -> "Weights":
        """Same names, new values."""
        return Weights(self.names, np.asarray(values, np.float32), self.face if face is None else face,
                       self.meta, self.pose, self.gaze)

    def to_json(self) -> dict[str, float]:
        """The JSON form used by sink.jsonl: {name: value}."""
        return self.as_dict()
