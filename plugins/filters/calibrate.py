"""filter.calibrate: neutral calibration; the performer's neutral face reads 0, their range 0..1.

Capture: the next `frames` packets with a face are the neutral face (their mean per name is
the neutral), then `range_frames` more in which the performer makes their widest
expressions (the maximum per name over the whole capture is stored). A capture starts
at start-up (`capture: true`, or `auto` with no saved calibration of that `name`), or
whenever an OSC message to `osc_address` arrives on `osc_host:osc_port`. A finished capture
is saved as `<name>.json` in the calibrations folder (plugins/calibration/store.py) and used at once;
while capturing, packets pass through with the previous calibration (or unchanged).

Mapping: y = (x - neutral) / (top - neutral), clamped to [0, 1], where top is the observed
maximum for shapes that moved at least `min_range` above neutral during the capture and
1.0 (the nominal top) for the rest. With `clamp: false` (signed coefficients) shapes that
did not move only have their neutral subtracted.
"""

from __future__ import annotations

import logging

import numpy as np

from facegraph.engine import ConfigError, Field, NodeError, Schema
from facegraph.values.face import Expression

from facegraph.plugins.calibration import store as store
from facegraph.plugins.filters.channels import ChannelFilter, has_face, map_tracks
from facegraph.plugins.calibration.trigger import OscTrigger

log = logging.getLogger("facegraph")


class Calibrator:
    """The mapping of one Calibration onto a stream's name order."""

    def __init__(self, calibration: store.Calibration, names: tuple[str, ...], min_range: float, clamp: bool):
        index = {n: i for i, n in enumerate(calibration.names)}
        order = np.array([index[n] for n in names])
        self.names = names
        self.neutral = np.asarray(calibration.neutral, np.float64)[order]
        top = np.asarray(calibration.maximum, np.float64)[order]
        moved = top - self.neutral >= min_range
        nominal = 1.0 - self.neutral if clamp else np.ones_like(self.neutral)
        self.scale = 1.0 / np.maximum(np.where(moved, top - self.neutral, nominal), 1e-3)
        self.clamp = clamp

    def __call__(self, values: np.ndarray) -> np.ndarray:
        y = (np.asarray(values, np.float64) - self.neutral) * self.scale
        return np.clip(y, 0.0, 1.0) if self.clamp else y


def mismatch_message(calibration: store.Calibration, path, names: tuple[str, ...],
                     node_id: str = "<node>") -> str | None:
    """Why `calibration` cannot be used on a stream with `names`, or None when it can."""
    have, want = set(calibration.names), set(names)
    if have == want:
        return None
    missing = [n for n in names if n not in have]
    extra = [n for n in calibration.names if n not in want]

    def some(items):
        return ", ".join(items[:5]) + (f" (+{len(items) - 5} more)" if len(items) > 5 else "")

    parts = []
    if missing:
        parts.append(f"the stream has {len(missing)} name(s) it lacks: {some(missing)}")
    if extra:
        parts.append(f"it has {len(extra)} name(s) the stream lacks: {some(extra)}")
    return (f"calibration '{calibration.name}' ({path}) does not match this stream's names: {'; '.join(parts)}; "
            f"capture a new one with --set {node_id}.capture=true or pick another name")


class CalibrateFilter(ChannelFilter):
    """Neutral calibration: the performer's neutral face reads 0 and their observed range 0..1.

    Captures the neutral face (and range) and saves it by name: at start (`capture: true`;
    `auto` captures when no calibration `name` is saved), or on an OSC message to
    `osc_address` at `osc_host:osc_port`. Saved as `<name>.json`
    in the calibrations folder (`dir`, default under the user's data dir). A saved
    calibration whose names differ from the stream's stops the graph with a clear error.
    """

    type_name = "filter.calibrate"
    chainable = True   # cheap, never blocks: may run on the thread of the node before it
    config_schema = Schema(
        name=Field(str, "default", "calibration name (file <name>.json)", check=store.check_name),
        dir=Field(str, "", "calibrations folder; default: calibrations/ under the user's data dir"),
        capture=Field((bool, str), "auto", "true: capture at start; false: use the saved one (it must "
                      "exist); auto: use the saved one, capture when there is none",
                      choices=[True, False, "auto"]),
        frames=Field(int, 30, "neutral frames to capture", min=1),
        range_frames=Field(int, 0, "frames after the neutral ones to observe the maximum of each shape", min=0),
        min_range=Field(float, 0.05, "a shape that moved less than this above neutral keeps top 1.0", min=1e-3),
        clamp=Field(bool, True, "clamp the result to [0, 1] (false for signed coefficients)"),
        osc_port=Field(int, None, "listen for a capture trigger on this UDP port (none: no listener)",
                       min=0, max=65535),
        osc_host=Field(str, "127.0.0.1", "address the trigger listener binds"),
        osc_address=Field(str, "/facegraph/calibrate", "OSC address that starts a capture"),
    )

    @classmethod
    def check_config(cls, config) -> None:
        if not config.osc_address.startswith("/"):
            raise ConfigError("osc_address", f"expected an OSC address starting with '/', found "
                                             f"{config.osc_address!r}")

    def open(self, ctx) -> None:
        super().open(ctx)
        c = self.config
        self.folder = store.calibrations_dir(c.dir)
        self.path = store.calibration_path(self.folder, c.name)
        self.calibration: store.Calibration | None = None
        self.mappers: dict[tuple[str, ...], Calibrator] = {}
        self.frames: list[np.ndarray] | None = None  # rows of the capture in progress
        self.capture_names: tuple[str, ...] | None = None
        self.trigger: OscTrigger | None = None
        if c.capture is not True:
            try:
                self.calibration = store.load(self.folder, c.name)
                log.info("node '%s': using calibration '%s' (%s)", self.id, c.name, self.path)
            except store.CalibrationFileError as exc:
                if c.capture is False or self.path.exists():
                    raise NodeError(f"{exc}; capture one with --set {self.id}.capture=true") from None
        if self.calibration is None:
            self.start_capture()
        if c.osc_port is not None:
            try:
                self.trigger = OscTrigger(c.osc_host, c.osc_port, c.osc_address, self.id)
            except OSError as exc:
                raise NodeError(f"config 'osc_port': cannot listen on {c.osc_host}:{c.osc_port}: "
                                f"{exc.strerror or exc}") from None
            log.info("node '%s': send OSC %s to %s:%d to recalibrate", self.id, c.osc_address, c.osc_host,
                     self.trigger.port)

    def start_capture(self) -> None:
        self.frames = []
        self.capture_names = None
        log.info("node '%s': calibrating: hold a neutral face for %d frames%s", self.id, self.config.frames,
                 f", then make your widest expressions for {self.config.range_frames}"
                 if self.config.range_frames else "")

    def process(self, packets):
        packet = packets["in"]
        value = self.sanitize(packet)
        if self.trigger is not None and self.trigger.take():
            self.start_capture()
        if not has_face(value):
            return value
        if self.frames is not None:
            self._capture(value)
        if self.calibration is None:
            return value
        return self._apply(value)

    def _capture(self, value) -> None:
        names, values = _first_track(value)
        if self.capture_names is None:
            self.capture_names = names
        elif names != self.capture_names:
            self.ctx.count_error(ValueError("names changed during calibration; capture restarted"))
            self.frames, self.capture_names = [], names
        self.frames.append(np.asarray(values, np.float64))
        c = self.config
        if c.range_frames and len(self.frames) == c.frames:
            log.info("node '%s': neutral captured; now make your widest expressions for %d frames", self.id,
                     c.range_frames)
        if len(self.frames) >= c.frames + c.range_frames:
            rows = np.stack(self.frames)
            calibration = store.Calibration(c.name, names, tuple(rows[:c.frames].mean(0).tolist()),
                                            tuple(rows.max(0).tolist()), c.frames, _stream_label(value))
            self.frames = None
            try:
                path = store.save(calibration, self.folder)
                log.info("node '%s': calibration '%s' saved to %s", self.id, c.name, path)
            except OSError as exc:
                self.ctx.count_error(OSError(f"cannot save calibration to {self.folder}: {exc}"))
            self.calibration, self.mappers = calibration, {}

    def _apply(self, value):
        return map_tracks(value, lambda key, names, values, pose: (self._mapper(names)(values), pose))

    def _mapper(self, names: tuple[str, ...]) -> Calibrator:
        mapper = self.mappers.get(names)
        if mapper is None:
            problem = mismatch_message(self.calibration, self.path, names, self.id)
            if problem:
                raise NodeError(problem)
            mapper = self.mappers[names] = Calibrator(self.calibration, names, self.config.min_range,
                                                      self.config.clamp)
        return mapper

    def close(self) -> None:
        if self.trigger is not None:
            self.trigger.close()


def _first_track(value):
    if isinstance(value, Expression):
        return value.faces[0].names, value.faces[0].values
    return value.names, value.values


def _stream_label(value) -> str:
    if isinstance(value, Expression):
        return f"Expression[{value.regressor}]" if value.regressor else "Expression"
    return "Weights"
