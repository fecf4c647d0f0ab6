"""The face mesh's left-right pairing of its 478 points, for reading a mirrored crop.

A face seen in a mirror is another face to the landmark model, and its errors there are not the
same as on the original: reading both and averaging (the mirror read flipped back and its points
renamed to their counterparts) cancels the part of the model's error that is not symmetric, the
classic test-time flip. The pairing comes from MediaPipe's canonical face: each vertex's partner is
the vertex nearest its mirror image (x -> -x); the iris points (468-477, not in the canonical
mesh) pair centre with centre and each side with the other iris's opposite side.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from facegraph.plugins.face.mediapipe import bundle
from facegraph.plugins.face.mediapipe.canonical_face import parse_canonical_face

IRIS_PARTNERS = (473, 476, 475, 474, 477, 468, 471, 470, 469, 472)   # of 468..477


@lru_cache(maxsize=4)
def mirror_index(model: str = "") -> np.ndarray:
    """(478,) index: point i of a face is point mirror_index[i] of its mirror image."""
    vertices = parse_canonical_face(bundle.member(model, bundle.GEOMETRY)).vertices.astype(np.float64)
    mirrored = vertices * (-1.0, 1.0, 1.0)
    distances = ((mirrored[:, None, :] - vertices[None, :, :]) ** 2).sum(-1)
    index = np.concatenate([distances.argmin(1), IRIS_PARTNERS])
    if not (index[index] == np.arange(len(index))).all():
        raise ValueError("the canonical face's mirror pairing is not one-to-one")
    index.setflags(write=False)   # cached and shared
    return index


def usable_cores() -> int:
    """CPUs this process may run on (its affinity where the OS has one, e.g. under taskset or a cpuset)."""
    import os

    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:   # macOS, Windows
        return os.cpu_count() or 1
