"""Accuracy per camera condition: which head turns, framings and lights a mapper reads well.

    rows = view_table(views)                                  # (n, len(COLUMNS)) float32
    report = condition_report(pred, truth, rows, threshold)   # {condition: {samples, mae, mae_active}}

A held-out sample belongs to every condition it meets (a turned head under a side light
counts in both); `frontal` are the samples rendered exactly as the rig's frontal render.
"""

from __future__ import annotations

import numpy as np

COLUMNS = ("yaw", "pitch", "roll", "zoom", "shift_x", "shift_y", "light_azimuth", "light_elevation",
           "light_intensity", "background_grey", "frontal")

CONDITIONS = {
    "frontal": lambda r: r[:, 10] > 0.5,
    "yaw_over_10": lambda r: np.abs(r[:, 0]) >= 10,
    "pitch_over_10": lambda r: np.abs(r[:, 1]) >= 10,
    "roll_over_6": lambda r: np.abs(r[:, 2]) >= 6,
    "zoomed_out_below_0.92": lambda r: r[:, 3] < 0.92,
    "off_centre_over_4pct": lambda r: np.hypot(r[:, 4], r[:, 5]) >= 0.04,
    "side_light_over_30": lambda r: np.abs(r[:, 6]) >= 30,
    "dim_light_below_0.85": lambda r: r[:, 8] < 0.85,
    "dark_background_below_0.35": lambda r: r[:, 9] < 0.35,
}


def view_table(views) -> np.ndarray:
    """One row of COLUMNS per View; a light or background left to the rig reads as NaN."""
    from facegraph.plugins.rigs.view import FRONTAL

    def value(v):
        return np.nan if v is None else float(v)

    return np.array([[v.yaw, v.pitch, v.roll, v.zoom, v.shift[0], v.shift[1], value(v.light_azimuth),
                      value(v.light_elevation), v.light_intensity,
                      np.nan if v.background is None else float(np.mean(v.background)), float(v == FRONTAL)]
                     for v in views], np.float32).reshape(len(views), len(COLUMNS))


def condition_report(pred: np.ndarray, truth: np.ndarray, rows: np.ndarray, threshold: float) -> dict:
    """MAE and active-weight MAE of the samples in each condition (conditions with no sample are left out)."""
    err = np.abs(pred - truth)
    out = {}
    with np.errstate(invalid="ignore"):
        for name, test in CONDITIONS.items():
            member = test(rows)
            if not member.any():
                continue
            active = truth[member] > threshold
            out[name] = {"samples": int(member.sum()), "mae": round(float(err[member].mean()), 4),
                         "mae_active": round(float(err[member][active].mean()), 4) if active.any() else None}
    return out
