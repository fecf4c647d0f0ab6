"""The JSON form of packet values (sink.jsonl, stats, the preview)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np


def to_jsonable(value: Any) -> Any:
    """Turn a packet value into plain JSON types.

    Value classes provide `to_json()`; an image array becomes {"shape": [h, w, c]}
    (frames are never dumped pixel by pixel); numpy scalars become numbers.
    """
    if hasattr(value, "to_json"):
        return value.to_json()
    if isinstance(value, np.ndarray):
        if value.dtype == np.uint8 and value.ndim in (2, 3):
            return {"shape": list(value.shape)}
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    return value
