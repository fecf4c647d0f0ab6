"""Other people of a rig's topology: a smooth random face-shape field and random colouring.

    person = varied_person(geometry, seed=7, strength=1.0)     # any rig: no identity model needed
    vertices = person.deformed(geometry, weights)              # the expression on this person's face
    image = renderer.render_vertices(vertices, view, colors=person.colors)

A user is never the rig: a mapper trained on renders of the rig alone learns how the face tracker
reads *that* face. Training renders each sample on a varied person (`rig train --people`) and reads
it against that person's own neutral, so the mapper learns what does not depend on the face.

The shape field is a sum of `BUMPS` Gaussian bumps with random centres inside the neutral's
bounding box, widths of 18-40 % of the face and random 3D directions, plus a random widening or
narrowing of the face in x and y, scaled so its RMS over the vertices is `strength` x
`RMS_SHIFT` of the face size and clipped so no vertex moves more than `strength` x `MAX_SHIFT`.
At strength 1 that matches the ICT FaceKit's identity modes at coefficients up to +-3 (2-3 % RMS
of the face). The expression deltas apply unchanged (as the FaceKit applies its generic deltas
to every identity). The colouring draws a new skin tone and rescales how far each vertex colour
lies from the skin's (lips, brows, eyes and mouth interior keep their place, with new contrast).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BUMPS = 6
RMS_SHIFT = 0.025   # of the face size (the neutral's larger bounding-box side in x, y)
MAX_SHIFT = 0.07
TRAINING_STREAM = 0x9E0   # seed streams: training's people and held-out performers never share one
PERFORMER_STREAM = 0x9E1


@dataclass(frozen=True)
class Person:
    """A face of the rig's topology: a vertex offset from the rig's neutral (V, 3) and vertex colours (V, 3)."""

    offset: np.ndarray
    colors: np.ndarray
    label: str = ""

    def deformed(self, geometry, weights: np.ndarray) -> np.ndarray:
        return geometry.deformed(weights) + self.offset

    def moved(self, geometry) -> dict:
        """How far the face moved from the rig's: RMS and max vertex shift in % of the face size."""
        shift = np.linalg.norm(self.offset, axis=1)
        size = face_size(geometry.neutral)
        return {"rms_percent": round(100 * float(np.sqrt((shift ** 2).mean())) / size, 2),
                "max_percent": round(100 * float(shift.max()) / size, 2)}


def face_size(neutral: np.ndarray) -> float:
    lo, hi = neutral[:, :2].min(0), neutral[:, :2].max(0)
    return float(max(hi - lo))


def shape_field(neutral: np.ndarray, rng: np.random.Generator, strength: float) -> np.ndarray:
    """(V, 3) a bounded smooth random offset of every vertex."""
    neutral = np.asarray(neutral, np.float64)
    if strength <= 0:
        return np.zeros(neutral.shape, np.float32)
    lo, hi = neutral.min(0), neutral.max(0)
    size = face_size(neutral)
    centre = (lo + hi) / 2
    field = np.zeros_like(neutral)
    for _ in range(BUMPS):
        at = lo + rng.uniform(0, 1, 3) * (hi - lo)
        width = size * rng.uniform(0.18, 0.40)
        direction = rng.normal(0, 1, 3)
        falloff = np.exp(-((neutral - at) ** 2).sum(1) / (2 * width * width))
        field += falloff[:, None] * direction
    field += (neutral - centre) * np.array([rng.normal(0, 0.6), rng.normal(0, 0.6), 0.0])   # wider / longer faces
    rms = float(np.sqrt((field ** 2).sum(1).mean()))
    field *= strength * RMS_SHIFT * size / max(rms, 1e-12)
    length = np.linalg.norm(field, axis=1, keepdims=True)
    limit = strength * MAX_SHIFT * size
    field *= np.minimum(1.0, limit / np.maximum(length, 1e-12))
    return field.astype(np.float32)


def recolour(colors: np.ndarray, rng: np.random.Generator, strength: float) -> np.ndarray:
    """(V, 3) colours with a new skin tone and new contrast of the other parts against it."""
    colors = np.asarray(colors, np.float32)
    if strength <= 0:
        return colors
    skin = np.median(colors, axis=0)    # most of a face's vertices are skin
    luminance = colors @ np.array([0.3, 0.59, 0.11], np.float32)
    dark = (luminance < luminance.mean() - 0.2)[:, None]       # brows, pupils, the mouth's inside
    brightness = np.exp(rng.normal(0, 0.2 * strength))
    tint = 1 + rng.normal(0, 0.05 * strength, 3)
    new_skin = np.clip(skin * brightness * tint, 0.05, 1.0)
    contrast_dark = np.exp(rng.normal(0, 0.2 * strength))
    contrast_other = np.exp(rng.normal(0, 0.25 * strength))    # lip redness, sclera, teeth
    difference = colors - skin
    out = new_skin + difference * np.where(dark, contrast_dark, contrast_other)
    return np.clip(out, 0.0, 1.0).astype(np.float32)


def varied_person(geometry, seed: int, strength: float = 1.0, stream: int = TRAINING_STREAM) -> Person:
    """The person number `seed` of a seed stream: deterministic, so workers rebuild it from two ints."""
    rng = np.random.default_rng([stream, int(seed)])
    return Person(shape_field(geometry.neutral, rng, strength), recolour(geometry.colors, rng, strength),
                  f"varied {stream:x}:{seed}")
