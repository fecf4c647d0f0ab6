"""What a face tracker reads of each shape of a rig: the scores that move when the shape is on alone.

    shapes = shape_responses(rig, track, names, neutral)   # {shape: {detected, top, hint, responds, max_change}}

`track(weights)` renders the rig at `weights` and returns the tracker's scores (or None: no face);
`neutral` is its scores on the neutral render. A shape "responds" when one of its ARKit hints
(or its own name, for an ARKit-named rig) moves by more than 0.1. Used by the sample rigs'
check_tracker.py scripts.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

RESPONDS = 0.1   # a hint score moving more than this counts as read


def shape_responses(rig, track: Callable[[np.ndarray], np.ndarray | None], names: Sequence[str],
                    neutral: np.ndarray | None) -> dict[str, dict]:
    """One entry per rig shape at weight 1 alone: detected, and with a neutral, the top 3 score
    changes, the hint scores' changes, whether a hint responds, and the largest change."""
    names = list(names)
    out = {}
    for i, shape in enumerate(rig.shapes):
        weights = np.zeros(len(rig.names), np.float32)
        weights[i] = 1.0
        scores = track(weights)
        entry: dict = {"detected": scores is not None}
        if scores is not None and neutral is not None:
            delta = scores - neutral
            entry["top"] = {names[k]: round(float(delta[k]), 3) for k in np.argsort(-np.abs(delta))[:3]}
            expected = shape.arkit or ((shape.name,) if shape.name in names else ())   # an ARKit-named rig
            entry["hint"] = {a: round(float(delta[names.index(a)]), 3) for a in expected if a in names}
            entry["responds"] = bool(entry["hint"]) and max(entry["hint"].values()) > RESPONDS
            entry["max_change"] = round(float(np.abs(delta).max()), 3)
        out[shape.name] = entry
    return out
