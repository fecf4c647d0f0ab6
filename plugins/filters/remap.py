"""filter.remap: per-shape dead zone, gain, offset and response curve, then clamp to [0, 1]."""

from __future__ import annotations

import fnmatch
import logging

import numpy as np

from facegraph.engine import ConfigError, Field, Schema
from facegraph.engine.errors import did_you_mean

from facegraph.plugins.filters.channels import ChannelFilter
from facegraph.values.easing import smoothstep

log = logging.getLogger("facegraph")

CURVES = ("linear", "smoothstep", "gamma")

# The settings one shape can have; `shapes` entries and the top-level defaults share them.
SHAPE_SCHEMA = Schema(
    dead_zone=Field(float, 0.0, "input below this becomes 0; above, rescaled so 1 stays 1", min=0, max=0.999),
    gain=Field(float, 1.0, "multiplier after the dead zone"),
    offset=Field(float, 0.0, "added after the gain"),
    curve=Field(str, "linear", "response curve on [0, 1]", choices=CURVES),
    gamma=Field(float, 1.0, "exponent of the gamma curve (<1 lifts small values, >1 suppresses them)",
                min=1e-3),
)


def _check_shapes(shapes: dict) -> str | None:
    for pattern, settings in shapes.items():
        if not isinstance(settings, dict):
            return f"'{pattern}': expected a map of {', '.join(SHAPE_SCHEMA.fields)}, found {settings!r}"
        try:
            SHAPE_SCHEMA.validate(settings)
        except ConfigError as exc:
            return f"'{pattern}': {exc}"
    return None


def apply_curve(x: np.ndarray, curve: str, gamma: float) -> np.ndarray:
    """A response curve on values already clamped to [0, 1]."""
    if curve == "smoothstep":
        return smoothstep(x)
    if curve == "gamma":
        return np.power(x, gamma)
    return x


class RemapFilter(ChannelFilter):
    """Per-shape dead zone, gain, offset and response curve (linear, smoothstep, gamma), then clamp.

    Each value goes: dead zone (|v| below `dead_zone` -> 0, above rescaled so 1 stays 1) ->
    `gain * v + offset` -> clamp to [0, 1] -> curve -> clamp. The top-level keys are the
    defaults; `shapes` maps a name or glob (`mouth*`, `eye*Left`) to overrides, applied in
    order, so later entries win: put general globs first. `clamp: false` skips the clamps
    (for signed coefficients); the curves then see the unclamped value.
    """

    type_name = "filter.remap"
    chainable = True   # cheap, never blocks: may run on the thread of the node before it
    config_schema = SHAPE_SCHEMA | Schema(
        shapes=Field(dict, {}, "name or glob -> {dead_zone, gain, offset, curve, gamma}", check=_check_shapes),
        clamp=Field(bool, True, "clamp results to [0, 1]"),
    )

    def open(self, ctx) -> None:
        super().open(ctx)
        self.tables: dict[tuple[str, ...], tuple] = {}

    def _table(self, names: tuple[str, ...]) -> tuple:
        """Per-name parameter arrays for one name list (computed once per distinct list)."""
        table = self.tables.get(names)
        if table is not None:
            return table
        c = self.config
        defaults = {k: getattr(c, k) for k in SHAPE_SCHEMA.fields}
        rows = [dict(defaults) for _ in names]
        for pattern, settings in c.shapes.items():
            matched = [i for i, name in enumerate(names) if fnmatch.fnmatchcase(name, pattern)]
            if not matched:
                log.warning("node '%s' (filter.remap): shapes entry '%s' matches no name in the stream%s",
                            self.id, pattern, did_you_mean(pattern, names))
            for i in matched:
                rows[i].update(settings)
        dz = np.array([r["dead_zone"] for r in rows], np.float64)
        gain = np.array([r["gain"] for r in rows], np.float64)
        offset = np.array([r["offset"] for r in rows], np.float64)
        curves = {}
        for i, r in enumerate(rows):
            curves.setdefault((r["curve"], r["gamma"]), []).append(i)
        table = (dz, gain, offset, [(curve, gamma, np.array(idx)) for (curve, gamma), idx in curves.items()])
        self.tables[names] = table
        return table

    def filter_track(self, key, names, values, pose, t):
        dz, gain, offset, curves = self._table(names)
        x = np.asarray(values, np.float64)
        x = np.sign(x) * np.maximum(np.abs(x) - dz, 0.0) / (1.0 - dz)  # symmetric: signed coefficients too
        x = gain * x + offset
        if self.config.clamp:
            x = np.clip(x, 0.0, 1.0)
        out = x.copy()
        for curve, gamma, idx in curves:
            if curve == "gamma" and not self.config.clamp:
                out[idx] = np.sign(x[idx]) * np.power(np.abs(x[idx]), gamma)  # defined for signed values
            else:
                out[idx] = apply_curve(x[idx], curve, gamma)
        if self.config.clamp:
            out = np.clip(out, 0.0, 1.0)
        return out, pose
