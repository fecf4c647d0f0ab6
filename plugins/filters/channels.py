"""Shared plumbing of the filters: one code path for Weights and Expression, and NaN/inf repair.

A stream is seen as *tracks*: a Weights stream is one track (key ""), an Expression has one
track per face (key = track_id; faces sharing an id get (track_id, n) keys so their states do
not mix). Each track is (names, values, pose); a Weights track's pose is the one its mapper kept. Per-track states are kept for the
`MAX_TRACKS` most recent keys only: trackers hand out new ids whenever a face is re-found. `ChannelFilter` is the
base node: it checks the input type, repairs non-finite values (a NaN pose becomes the last good
pose or None, a NaN gaze None; the `sanitize` helper), and hands each track of a
packet that has a face to `filter_track`; packets without a face pass through untouched
(filter.hold is the node that decides what "no face" looks like).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Hashable
from typing import Any

import numpy as np

from facegraph.engine import Input, Node, Output
from facegraph.values.face import Expression, Pose
from facegraph.engine.packet import Packet
from facegraph.engine.ports import SameAs, one_of
from facegraph.values.ports import EXPRESSION, WEIGHTS
from facegraph.values.weights import Weights

from facegraph.values.pose import pose_is_finite, pose_to_vector, vector_to_pose

WEIGHTS_OR_EXPRESSION = one_of(WEIGHTS, EXPRESSION)
WEIGHTS_KEY = ""
MAX_TRACKS = 16

# (key, names, values, pose) -> (values, pose)
TrackFn = Callable[[Hashable, tuple[str, ...], np.ndarray, Pose | None], tuple[np.ndarray, Pose | None]]


def check_value(value: Any) -> None:
    """Raise TypeError unless `value` is Weights or Expression (an `Any` upstream can send anything)."""
    if not isinstance(value, (Weights, Expression)):
        raise TypeError(f"expected Weights or Expression, found {type(value).__name__}")


def has_face(value: Weights | Expression) -> bool:
    """False for Weights a mapper marked as no-face and for an Expression with no faces."""
    return value.face if isinstance(value, Weights) else bool(value.faces)


def track_keys(value: Expression) -> list[Hashable]:
    """The state key of each face: its track_id, or (track_id, n) for the n-th repeat of an id."""
    seen: dict[int, int] = {}
    keys: list[Hashable] = []
    for face in value.faces:
        n = seen.get(face.track_id, 0)
        seen[face.track_id] = n + 1
        keys.append(face.track_id if n == 0 else (face.track_id, n))
    return keys


def remember(states: dict, key: Hashable, state: Any) -> Any:
    """Store `state` under `key` as the newest entry, dropping the oldest beyond MAX_TRACKS."""
    states.pop(key, None)
    states[key] = state
    while len(states) > MAX_TRACKS:
        del states[next(iter(states))]
    return state


def map_tracks(value: Weights | Expression, fn: TrackFn) -> Weights | Expression:
    """A value of the same type whose every track went through `fn`."""
    if isinstance(value, Weights):
        values, pose = fn(WEIGHTS_KEY, value.names, value.values, value.pose)
        return dataclasses.replace(value.replace(values), pose=pose)
    faces = []
    for key, face in zip(track_keys(value), value.faces):
        values, pose = fn(key, face.names, face.values, face.pose)
        faces.append(dataclasses.replace(face, values=values, pose=pose))
    return dataclasses.replace(value, faces=tuple(faces))


class Sanitizer:
    """Replaces NaN/inf by the last good value of the same channel (0 before any), per track."""

    def __init__(self) -> None:
        self.good: dict[Hashable, tuple[tuple[str, ...], np.ndarray]] = {}
        self.good_pose: dict[Hashable, Pose] = {}

    def track(self, key: Hashable, names: tuple[str, ...], values: np.ndarray, pose: Pose | None,
              remember_it: bool = True) -> tuple[np.ndarray, Pose | None, int]:
        """(repaired values, repaired pose, number of bad numbers replaced)."""
        bad = 0
        finite = np.isfinite(values)
        if not finite.all():
            bad = int((~finite).sum())
            last = self.good.get(key)
            fill = last[1] if last is not None and last[0] == names else np.zeros(len(names), np.float32)
            values = np.where(finite, values, fill).astype(np.float32)
        if pose is not None and not pose_is_finite(pose):
            bad += 1
            pose = self.good_pose.get(key)  # None when there never was a good one: no pose beats a NaN pose
        if remember_it:
            remember(self.good, key, (names, values))
            if pose is not None:
                remember(self.good_pose, key, pose)
        return values, pose, bad

    def clean(self, value: Weights | Expression) -> tuple[Weights | Expression, int]:
        """The repaired value and how many numbers were replaced (no-face Weights do not teach it)."""
        total = 0
        learn = has_face(value)

        def fix(key, names, values, pose):
            nonlocal total
            values, pose, bad = self.track(key, names, values, pose, learn)
            total += bad
            return values, pose

        if isinstance(value, Weights):
            if value.gaze is not None and not value.gaze.is_finite():
                total += 1
                value = dataclasses.replace(value, gaze=None)  # no gaze beats a NaN gaze
            if np.isfinite(value.values).all() and (value.pose is None or pose_is_finite(value.pose)):
                if learn:
                    self.good[WEIGHTS_KEY] = (value.names, value.values)
                    if value.pose is not None:
                        remember(self.good_pose, WEIGHTS_KEY, value.pose)
                return value, total  # the common case: no copy
        if isinstance(value, Expression) and all(
                np.isfinite(f.values).all() and (f.pose is None or pose_is_finite(f.pose)) for f in value.faces):
            for key, f in zip(track_keys(value), value.faces):
                self.track(key, f.names, f.values, f.pose)
            return value, 0
        return map_tracks(value, fix), total


def sanitize(sanitizer: Sanitizer, packet: Packet, count_error: Callable[..., None]) -> Weights | Expression:
    """The packet's value, type-checked, with non-finite numbers replaced (each repair is one `count_error`).

    Any node taking Weights or Expression uses it with a Sanitizer of its own (animate.peak does).
    """
    value = packet.value
    check_value(value)
    if (isinstance(value, Weights) and value.face and value.pose is None and value.gaze is None
            and np.isfinite(value.values).all()):
        sanitizer.good[WEIGHTS_KEY] = (value.names, value.values)  # one key: no pruning needed
        return value  # hot path: one finite check, no copies
    value, bad = sanitizer.clean(value)
    if bad:
        count_error(ValueError(f"{bad} non-finite value(s) replaced by the last good value"), packet.seq)
    return value


class ChannelFilter(Node):
    """Base of the filters: typed `in`/`out`, NaN/inf repair, per-track `filter_track`."""

    inputs = {"in": Input(WEIGHTS_OR_EXPRESSION, "Weights or Expression")}
    outputs = {"out": Output(SameAs("in"), "the same type, filtered")}

    def open(self, ctx) -> None:
        super().open(ctx)
        self.sanitizer = Sanitizer()

    def sanitize(self, packet: Packet) -> Weights | Expression:
        """The packet's value, type-checked, with non-finite numbers replaced (and counted)."""
        return sanitize(self.sanitizer, packet, self.ctx.count_error)

    def process(self, packets: dict[str, Packet]) -> Any:
        packet = packets["in"]
        value = self.sanitize(packet)
        if not has_face(value):
            return value
        return map_tracks(value, lambda key, names, values, pose: self.filter_track(key, names, values, pose,
                                                                                    packet.t))

    def filter_track(self, key: Hashable, names: tuple[str, ...], values: np.ndarray, pose: Pose | None,
                     t: float) -> tuple[np.ndarray, Pose | None]:
        """Filter one track at packet time `t`; return (values, pose)."""
        raise NotImplementedError


RESET_GAP = 2.0   # seconds: a larger jump in packet time restarts the smoothers


class SmoothingFilter(ChannelFilter):
    """A ChannelFilter with one smoother for the channels and one for the pose, per track.

    Subclasses implement `make_smoothers()` -> (channels, pose), each called as f(x, t);
    a track whose names change starts afresh. The pose is smoothed when config `pose` is set.
    """

    def open(self, ctx) -> None:
        super().open(ctx)
        self.filters: dict = {}
        self._last_t: float | None = None

    def make_smoothers(self) -> tuple[Callable, Callable]:
        raise NotImplementedError

    def process(self, packets: dict[str, Packet]) -> Any:
        """Check the packet's time first: the smoothers integrate over it (see `check_time`)."""
        if self.check_time(packets["in"]):
            return super().process(packets)
        return None

    def check_time(self, packet: Packet) -> bool:
        """False (and a counted error) for a packet to drop: a non-finite time, or one slightly before the last.

        A NaN once made every later output NaN; t = 1e12 froze the output for good. A jump of more
        than RESET_GAP s either way (a pause, a new take, a glitch and back) starts the smoothers
        afresh; a jump back is also counted, its packet kept.
        """
        t = packet.t
        if not np.isfinite(t):
            self.ctx.count_error(ValueError(f"packet time t={t!r} is not finite; packet dropped"), packet.seq)
            return False
        last = self._last_t
        if last is not None and abs(t - last) > RESET_GAP:
            self.filters.clear()
            if t < last:
                self.ctx.count_error(ValueError(f"packet time went back {last - t:.3f} s; smoothing restarted"),
                                     packet.seq)
        elif last is not None and t < last:
            self.ctx.count_error(ValueError(f"packet time t={t:.6f} is before the last ({last:.6f}); "
                                            "packet dropped"), packet.seq)
            return False
        self._last_t = t
        return True

    def filter_track(self, key, names, values, pose, t):
        state = self.filters.get(key)
        if state is None or state[0] != names:
            state = (names, *self.make_smoothers())
        _, channels, pose_smoother = remember(self.filters, key, state)  # newest last: old ids drop out
        values = channels(values, t)
        if pose is not None and self.config.pose:
            pose = vector_to_pose(pose_smoother(pose_to_vector(pose), t))
        return values, pose


__all__ = ["ChannelFilter", "SmoothingFilter", "MAX_TRACKS", "RESET_GAP", "Sanitizer", "WEIGHTS_OR_EXPRESSION", "check_value", "has_face",
           "map_tracks", "remember", "track_keys"]
