"""mapper.rename: coefficient name -> rig name, with an optional gain per shape (then clamped)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from facegraph.engine import Field, Schema
from facegraph.engine.errors import ConfigError, did_you_mean
from facegraph.values.ports import EXPRESSION
from facegraph.values.arkit import NAMES as BLENDSHAPE_NAMES

from facegraph.plugins.mappers.base import Mapper, check_regressor_field, column_index

# Built-in maps: `arkit` keeps MediaPipe's 51 ARKit names as they are (all but its `_neutral`;
# ARKit's tongueOut has no MediaPipe score), for a Perfect Sync / ARKit-named avatar.
PRESETS: dict[str, dict[str, str]] = {"arkit": {name: name for name in BLENDSHAPE_NAMES if name != "_neutral"}}


def _preset_map(config) -> dict:
    """The preset's map updated by `map` (entries added or overriding, e.g. a gain on one shape)."""
    if config.preset and config.preset not in PRESETS:
        raise ConfigError("preset", f"unknown preset {config.preset!r}{did_you_mean(config.preset, PRESETS)} "
                                    f"(known: {', '.join(PRESETS)})")
    return {**PRESETS.get(config.preset, {}), **config.map}


def _parse_map(raw: Mapping) -> tuple[tuple[str, ...], tuple[str, ...], np.ndarray]:
    sources, targets, gains = [], [], []
    for src, spec in raw.items():
        if isinstance(spec, str):
            dst, gain = spec, 1.0
        elif isinstance(spec, Mapping) and set(spec) <= {"to", "gain"}:
            dst, gain = spec.get("to", src), spec.get("gain", 1.0)
        else:
            raise ConfigError(f"map.{src}", f"expected a target name or {{to: NAME, gain: G}}, found {spec!r}")
        if not isinstance(dst, str) or not dst:
            raise ConfigError(f"map.{src}", f"expected a target name, found {dst!r}")
        if isinstance(gain, bool) or not isinstance(gain, (int, float)) or not np.isfinite(gain):
            raise ConfigError(f"map.{src}.gain", f"expected a finite number, found {gain!r}")
        sources.append(str(src))
        targets.append(dst)
        gains.append(float(gain))
    if len(set(targets)) != len(targets):
        dup = next(t for t in targets if targets.count(t) > 1)
        raise ConfigError("map", f"two coefficients map to '{dup}'")
    return tuple(sources), tuple(targets), np.array(gains, np.float32)


class RenameMapper(Mapper):
    """Renames coefficients to rig shapes (e.g. ARKit names to Live Link Face or a rig's own), times a gain.

    `map: {jawOpen: JawOpen, mouthSmileLeft: {to: MouthSmile_L, gain: 1.3}}`; `preset: arkit`
    is the identity map of the 51 ARKit names (then `map` adds or overrides entries, e.g.
    `{mouthSmileLeft: {gain: 1.3}}`). Outputs follow the map's order and are clamped to [0, 1]
    (unless `clamp: false`). A coefficient the
    expression lacks is a counted error for that frame. `regressor` (optional) restricts the
    input to one coefficient set.
    """

    type_name = "mapper.rename"
    config_schema = (Schema(
        map=Field(dict, {}, "{coefficient: target name} or {coefficient: {to: name, gain: g}}; with a preset, "
                  "entries added to or replacing the preset's"),
        preset=Field(str, "", "a built-in map: arkit (the 51 ARKit names unchanged); '' = `map` alone"))
        | Mapper.config_schema
        | Schema(clamp=Field(bool, True, "clamp outputs to [0, 1]"),
                 regressor=Field(str, "", "accept only this coefficient set (e.g. mediapipe.blendshapes52); '' = any")))

    @classmethod
    def check_config(cls, config) -> None:
        merged = _preset_map(config)
        if not merged:
            raise ConfigError("map", "expected at least one coefficient -> name entry, or preset: arkit")
        _parse_map(merged)
        check_regressor_field(config.regressor)

    @classmethod
    def input_types(cls, config):
        return {"expression": EXPRESSION.of(config.regressor) if config.regressor else EXPRESSION}

    def open(self, ctx):
        super().open(ctx)
        self.sources, self.names, self.gains = _parse_map(_preset_map(self.config))
        self._columns: dict[tuple[str, ...], np.ndarray] = {}

    def map_face(self, face):
        idx = self._columns.get(face.names)
        if idx is None:
            idx = column_index(self.sources, face.names, f"node '{self.id}'")
            idx = np.arange(len(face.names)) if idx is None else idx
            self._columns[face.names] = idx
        values = face.values[idx] * self.gains
        if not np.all(np.isfinite(values)):  # a NaN would pass np.clip; count it as a bad packet instead
            bad = self.sources[int(np.flatnonzero(~np.isfinite(values))[0])]
            raise ValueError(f"node '{self.id}': coefficient '{bad}' is not a finite number")
        return np.clip(values, 0.0, 1.0) if self.config.clamp else values
