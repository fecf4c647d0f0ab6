"""sink.livelink: one Unreal Live Link Face UDP datagram per frame (MetaHuman, Live Link's ARKit source).

The datagram, big-endian: u8 version 6; i32 length + UTF-8 device id; i32 length + UTF-8 subject
name; frame time as i32 frame number, f32 sub-frame, i32 rate numerator, i32 rate denominator;
then, with a face, u8 count 61 and 61 f32 in Unreal's EARFaceBlendShape order (ARKit's 52 shapes,
then HeadYaw, HeadPitch, HeadRoll, Left/RightEye Yaw/Pitch/Roll in radians). A frame without a
face (or with a NaN anywhere) ends after the frame time.
"""

from __future__ import annotations

import logging
import math
import socket
import struct
import time
import uuid
from datetime import datetime

import numpy as np

from facegraph.engine import ConfigError, Field, Input, Schema, Sink
from facegraph.values.ports import WEIGHTS

from facegraph.plugins.net.udp_peer import UdpPeer, describe

from facegraph.plugins.sinks.csv import ANGLES_AT, LIVE_LINK_FACE_COLUMNS
from facegraph.plugins.sinks.head import live_link_angles, usable_gaze, usable_pose

log = logging.getLogger("facegraph")

VERSION = 6
# Unreal's receiver (AppleARKitLiveLinkSource.cpp) reads into a buffer sized for 256 TCHARs per name and
# ignores datagrams not longer than the 61 floats plus two 1-character names: 255 bytes each keeps
# every face datagram inside both bounds.
MAX_NAME_BYTES = 255


def _udp_order() -> tuple[str, ...]:
    """EARFaceBlendShape order: the CSV's columns with JawLeft/JawRight and MouthLeft/MouthRight
    swapped back to ARKit's enum order (UDP indices 15/16 and 21/22)."""
    names = list(LIVE_LINK_FACE_COLUMNS)
    for a, b in (("JawLeft", "JawRight"), ("MouthLeft", "MouthRight")):
        i, j = names.index(a), names.index(b)
        names[i], names[j] = names[j], names[i]
    return tuple(names)


UDP_NAMES = _udp_order()
SHAPES = ANGLES_AT          # 52 blendshapes, then the 9 angles
assert UDP_NAMES[15:17] == ("JawLeft", "JawRight") and UDP_NAMES[21:23] == ("MouthLeft", "MouthRight")


def default_device_id() -> str:
    """A UUID stable on this machine (derived from the host name and hardware address)."""
    return str(uuid.uuid5(uuid.NAMESPACE_DNS, f"facegraph.{socket.gethostname()}.{uuid.getnode():012x}"))


def name_problem(name: str) -> str | None:
    """Why `name` cannot be a Live Link device id or subject name, or None."""
    if not name or not name.strip():
        return "expected a non-empty name"
    if any(ord(c) < 32 or ord(c) == 127 for c in name):
        return f"expected no control characters, found {name!r}"
    if len(name.encode("utf-8")) > MAX_NAME_BYTES:
        return f"expected at most {MAX_NAME_BYTES} UTF-8 bytes, found {len(name.encode('utf-8'))}"
    return None


def _lp_string(text: str) -> bytes:
    data = text.encode("utf-8")
    return struct.pack(">i", len(data)) + data


class LiveLinkEncoder:
    """Builds datagrams: the header once, per frame the frame time and the 61 floats."""

    def __init__(self, device_id: str, subject: str, rate: int):
        self.head = struct.pack(">B", VERSION) + _lp_string(device_id) + _lp_string(subject)
        self.rate = rate
        self._names: tuple[str, ...] | None = None
        self._slots = np.zeros(0, np.int64)
        self._keep = np.zeros(0, bool)
        self.unmapped: list[str] = []

    def _map(self, names: tuple[str, ...]) -> None:
        by_lower = {n.lower(): i for i, n in enumerate(UDP_NAMES[:SHAPES])}
        slots = [by_lower.get(n.lower(), -1) for n in names]
        self._slots = np.array([s for s in slots if s >= 0], np.int64)
        self._keep = np.array([s >= 0 for s in slots], bool)
        self.unmapped = [n for n, s in zip(names, slots) if s < 0]
        self._names = names

    def frame_time(self, seconds: float) -> bytes:
        """Frame number and sub-frame at `rate` for `seconds` (of the day), rate/1."""
        frames = seconds * self.rate
        number = math.floor(frames)
        return struct.pack(">ifii", number % 2**31, frames - number, self.rate, 1)

    def datagram(self, weights, seconds: float) -> bytes:
        """The frame's datagram; no face, or a NaN value or angle, gives the header and time alone."""
        base = self.head + self.frame_time(seconds)
        if not weights.face:
            return base
        if weights.names != self._names:
            self._map(tuple(weights.names))
        values = np.zeros(len(UDP_NAMES), np.float32)
        values[self._slots] = weights.values[self._keep]
        if weights.pose is not None and not usable_pose(weights.pose):
            return base                       # a NaN pose: tracking lost, "no face"
        if weights.gaze is not None and not usable_gaze(weights.gaze):
            return base
        values[SHAPES:] = live_link_angles(weights.pose, weights.gaze)
        if not np.isfinite(values).all():
            return base
        return base + struct.pack(">B", len(UDP_NAMES)) + values.astype(">f4").tobytes()


class LiveLinkSink(Sink):
    """Streams to Unreal's Live Link Face source over UDP (one datagram per frame, port 11111).

    In Unreal: Window > Live Link > Source > Live Link Face (or the LiveLinkFace/ARKit source);
    the subject `subject` appears and a MetaHuman's face Blueprint picks it. Names are matched
    case-insensitively to ARKit's 52 (eyeBlinkLeft -> EyeBlinkLeft), missing ones are 0, others
    left out (one warning). Head and eye angles come from the weights' pose and gaze in radians
    with the Live Link Face CSV's signs (plugins/sinks/head.py live_link_angles). No face, a NaN
    value, pose or gaze: the datagram ends after the frame time (Live Link's "no values").
    The socket never blocks: a full send buffer, an unreachable host or a refusal (nothing listens
    on the port: the host's ICMP answer) drops the frame (counted).
    """

    type_name = "sink.livelink"
    chainable = True   # cheap, never blocks: may run on the thread of the node before it
    inputs = {"weights": Input(WEIGHTS, "the weights to send (ARKit names)")}
    config_schema = Schema(
        host=Field(str, "127.0.0.1", "the machine running Unreal"),
        port=Field(int, 11111, "Unreal's Live Link Face UDP port", min=1, max=65535),
        subject=Field(str, "facegraph", "the Live Link subject name"),
        device_id=Field(str, "", "the device id Unreal tells senders apart by; '' = a UUID stable on this machine"),
        rate=Field(int, 60, "frame rate of the frame time sent (frames/s, denominator 1)", min=1, max=1000),
    )

    @classmethod
    def check_config(cls, config) -> None:
        for name in ("subject", "device_id"):
            value = getattr(config, name)
            if name == "device_id" and value == "":
                continue
            problem = name_problem(value)
            if problem:
                raise ConfigError(name, problem)

    def open(self, ctx):
        super().open(ctx)
        cfg = self.config
        self.peer = UdpPeer.to(cfg.host, cfg.port)
        self.address = self.peer.address
        self.device_id = cfg.device_id or default_device_id()
        self.encoder = LiveLinkEncoder(self.device_id, cfg.subject, cfg.rate)
        self.sent = self.dropped = 0
        self._warned: set[tuple[str, ...]] = set()
        self._t0: float | None = None
        self._base = 0.0

    def datagram(self, weights, t: float) -> bytes:
        """The datagram for weights captured at `t` (monotonic seconds); frame time is time of day."""
        if self._t0 is None:
            wall = datetime.now()
            self._t0 = t
            self._base = wall.hour * 3600 + wall.minute * 60 + wall.second + wall.microsecond / 1e6
        gram = self.encoder.datagram(weights, self._base + (t - self._t0))
        if self.encoder.unmapped and weights.names not in self._warned:
            self._warned.add(weights.names)
            log.warning("sink '%s': %d names are not ARKit blendshapes and are left out: %s", self.id,
                        len(self.encoder.unmapped), ", ".join(self.encoder.unmapped[:10]))
        return gram

    def process(self, packets):
        packet = packets["weights"]
        gram = self.datagram(packet.value, packet.t)
        try:
            self.peer.send(gram)
        except OSError:   # TargetRefused, BlockingIOError (buffer full), unreachable: drop this frame, keep going
            self.dropped += 1
            raise
        self.sent += 1

    def close(self):
        peer = getattr(self, "peer", None)
        if peer is not None:
            peer.close()
            log.info("sink '%s': sent %d frames to %s (%d dropped%s)", self.id, self.sent,
                     describe(self.address), self.dropped, f", {peer.refusals}" if peer.refused else "")
