"""The picture beside a `rig train` / `rig eval` report: per-shape error bars and a contact sheet, worst first.

    write_picture(rig, "report.png", report["held_out"], report.get("performers"), truth, predicted)

Top: one bar pair per shape, the active-weight MAE on held-out renders of the rig (blue) and on the
held-out performers (orange), with the rig's threshold scale (0 .. 0.5) drawn as grid lines. Below:
the `count` held-out samples the mapper got most wrong, each as the truth rendered on the rig next
to the rig rendered with the mapper's weights (frontal), with the sample's MAE and its two
largest errors named. A rigger sees at a glance which shapes to look at and what goes wrong.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from facegraph.engine.errors import FacegraphError

BAR_SCALE = 0.5      # active MAE at the bars' full height
TILE = 140
FONT = cv2.FONT_HERSHEY_SIMPLEX
RIG_COLOUR = (200, 120, 40)      # BGR
PERFORMER_COLOUR = (40, 140, 240)


def _bars(names, rig_errors: dict, performer_errors: dict | None, width: int) -> np.ndarray:
    height = 300
    image = np.full((height, width, 3), 255, np.uint8)
    top, bottom, left = 30, height - 80, 40
    slot = (width - left - 10) / max(len(names), 1)
    for level in (0.1, 0.2, 0.3, 0.4, 0.5):
        y = int(bottom - (bottom - top) * level / BAR_SCALE)
        cv2.line(image, (left, y), (width - 10, y), (225, 225, 225), 1)
        cv2.putText(image, f"{level:.1f}", (4, y + 4), FONT, 0.35, (90, 90, 90), 1, cv2.LINE_AA)
    cv2.putText(image, "active-weight MAE per shape: held-out renders (blue), held-out performers (orange)", (left, 18), FONT, 0.45,
                (0, 0, 0), 1, cv2.LINE_AA)
    for i, name in enumerate(names):
        x = int(left + i * slot)
        for k, (errors, colour) in enumerate(((rig_errors, RIG_COLOUR), (performer_errors or {}, PERFORMER_COLOUR))):
            value = errors.get(name)
            if value is None:
                continue
            h = int((bottom - top) * min(value, BAR_SCALE) / BAR_SCALE)
            x0 = int(x + k * slot / 2.4)
            cv2.rectangle(image, (x0, bottom - h), (int(x0 + slot / 2.6), bottom), colour, -1)
        label = np.full((12, 76, 3), 255, np.uint8)
        cv2.putText(label, name[:12], (0, 10), FONT, 0.33, (0, 0, 0), 1, cv2.LINE_AA)
        rotated = cv2.rotate(label, cv2.ROTATE_90_COUNTERCLOCKWISE)
        y0, x0 = bottom + 4, int(x + slot / 2 - 6)
        if x0 + 12 <= width:
            image[y0:y0 + 76, x0:x0 + 12] = np.minimum(image[y0:y0 + 76, x0:x0 + 12], rotated)
    return image


def _sheet(rig, truth: np.ndarray, predicted: np.ndarray, count: int, width: int) -> np.ndarray:
    from facegraph.plugins.rigs.render import Renderer

    renderer = Renderer.for_rig(rig, TILE)
    error = np.abs(predicted - truth).mean(1)
    worst = np.argsort(error)[::-1][:count]
    per_row = max(1, width // (2 * TILE + 10))
    rows = []
    for start in range(0, len(worst), per_row):
        row = np.full((TILE + 46, width, 3), 255, np.uint8)
        for j, k in enumerate(worst[start:start + per_row]):
            x = j * (2 * TILE + 10)
            row[:TILE, x:x + TILE] = renderer.render(truth[k])
            row[:TILE, x + TILE:x + 2 * TILE] = renderer.render(np.clip(predicted[k], 0, 1))
            off = np.argsort(np.abs(predicted[k] - truth[k]))[::-1][:3]
            cv2.putText(row, f"truth | mapper   MAE {error[k]:.3f}", (x + 2, TILE + 14), FONT, 0.4, (0, 0, 0), 1,
                        cv2.LINE_AA)
            text = ", ".join(f"{rig.names[i]} {truth[k, i]:.2f}->{predicted[k, i]:.2f}" for i in off[:2])
            cv2.putText(row, text[:52], (x + 2, TILE + 32), FONT, 0.33, (60, 60, 60), 1, cv2.LINE_AA)
        rows.append(row)
    return np.vstack(rows) if rows else np.zeros((0, width, 3), np.uint8)


def write_picture(rig, path: str | Path, held_out: dict, performers: dict | None, truth: np.ndarray,
                  predicted: np.ndarray, count: int = 8) -> Path:
    """Write the PNG; returns its path. `truth`/`predicted` are the held-out rows (n, shapes)."""
    width = max(900, 14 * len(rig.names) + 60)
    parts = [_bars(rig.names, held_out.get("per_shape_mae_active") or {},
                   (performers or {}).get("per_shape_mae_active"), width)]
    if len(truth):
        parts.append(_sheet(rig, np.asarray(truth, np.float32), np.asarray(predicted, np.float32), count, width))
    path = Path(path)
    ok, encoded = cv2.imencode(".png", np.vstack(parts))   # not imwrite: it fails on non-ASCII paths on Windows
    try:
        if not ok:
            raise OSError("PNG encoding failed")
        path.write_bytes(encoded.tobytes())
    except OSError as exc:
        raise FacegraphError(f"{path}: cannot write the report picture: {getattr(exc, 'strerror', None) or exc}") from None
    return path
