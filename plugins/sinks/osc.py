"""sink.osc: blendshape weights, head pose and gaze over OSC/UDP, as the VMC protocol or ARKit-named addresses."""

from __future__ import annotations

import logging
import re
import struct

import numpy as np
from pythonosc.parsing import osc_types
from pythonosc.osc_bundle_builder import IMMEDIATELY
from pythonosc.osc_message_builder import OscMessageBuilder

from facegraph.engine import ConfigError, Field, Input, NodeError, Schema, Sink
from facegraph.values.ports import WEIGHTS

from facegraph.plugins.net.udp_peer import UdpPeer, describe
from facegraph.plugins.rigs.rig import RigError

from facegraph.plugins.sinks.head import eye_rotation, fraction, to_unity, usable_gaze, usable_pose
from facegraph.values.pose import quaternion_xyzw
from facegraph.plugins.sinks.vmc_avatar import STANDARD, AvatarError, rest_positions

log = logging.getLogger("facegraph")

VMC_VAL, VMC_APPLY = "/VMC/Ext/Blend/Val", "/VMC/Ext/Blend/Apply"
VMC_BONE, VMC_OK, VMC_TIME = "/VMC/Ext/Bone/Pos", "/VMC/Ext/OK", "/VMC/Ext/T"
NAME_CASES = ("keep", "lower", "upper", "pascal", "camel")
ARKIT_HEAD = ("headYaw", "headPitch", "headRoll")
ARKIT_EYES = ("leftEyeYaw", "leftEyePitch", "rightEyeYaw", "rightEyePitch")
DEFAULT_PORTS = {"vmc": 39539, "arkit": 9000}
_OSC_FORBIDDEN = re.compile(r"[\s#*,?\[\]{}/]")  # characters OSC reserves in address parts
_BUNDLE_HEADER = 16  # "#bundle\0" + timetag
_ELEMENT_HEADER = 4  # size prefix of each bundle element
_BUNDLE_START = b"#bundle\0" + osc_types.write_date(IMMEDIATELY)  # python-osc's immediate timetag


def message(address: str, *args) -> bytes:
    """One OSC message datagram; floats go as 32-bit 'f' (VMC receivers accept only that)."""
    builder = OscMessageBuilder(address=address)
    for arg in args:
        builder.add_arg(arg, "f" if isinstance(arg, float) else None)
    return builder.build().dgram


_VMC_APPLY_MESSAGE = message(VMC_APPLY)
# /VMC/Ext/OK loaded=1, calibration state=3 (calibrated), calibration mode=0, tracking=1 (face) or 0
_VMC_OK = {True: message(VMC_OK, 1, 3, 0, 1), False: message(VMC_OK, 1, 3, 0, 0)}
_VMC_TIME_HEAD = message(VMC_TIME, 0.0)[:-4]
_BONE_HEADS = {name: message(VMC_BONE, name, *[0.0] * 7)[:-28] for name in ("Head", "Neck", "LeftEye", "RightEye")}


def cased(name: str, case: str) -> str:
    """`name` in a name case: keep, lower, upper, pascal (EyeBlinkLeft), camel (eyeBlinkLeft)."""
    if case == "lower":
        return name.lower()
    if case == "upper":
        return name.upper()
    if case == "pascal":
        return name[:1].upper() + name[1:]
    if case == "camel":
        return name[:1].lower() + name[1:]
    return name


def bone(name: str, rotation: np.ndarray, position: tuple[float, float, float]) -> bytes:
    """/VMC/Ext/Bone/Pos name, its rest local position, quaternion x y z w of a Unity-axes rotation.

    Receivers such as EVMC4U set the bone's local position from the message: (0, 0, 0) would put the
    head on the neck's origin (vmc_avatar.py)."""
    return _BONE_HEADS[name] + struct.pack(">7f", *position, *quaternion_xyzw(rotation))


class FrameEncoder:
    """Encodes one frame's messages, from templates built once per names tuple.

    Every message but its float arguments is the same frame after frame (address, type
    tags, the VMC shape name), so python-osc builds each message once with 0.0 and a frame
    only appends its big-endian float32 values: no per-frame address building or checks.
    """

    def __init__(self, protocol: str, prefix: str, single: bool, name_case: str = "keep"):
        self.protocol, self.prefix, self.name_case = protocol, prefix, name_case
        self.single = single and protocol == "arkit"   # one message carrying every value
        self._names: tuple[str, ...] | None = None
        self._heads: list[bytes] = []

    def _build(self, given: tuple[str, ...]) -> None:
        names = tuple(cased(n, self.name_case) for n in given)
        if self.single:
            full = message(self.prefix, *[0.0] * len(names))
            heads = [full[:-4 * len(names)] if names else full]
        elif self.protocol == "vmc":
            heads = [message(VMC_VAL, name, 0.0)[:-4] for name in names]
        else:
            for name in names:
                if not name or _OSC_FORBIDDEN.search(name):
                    raise ValueError(f"shape name {name!r} cannot be an OSC address part")
            heads = [message(f"{self.prefix}/{name}", 0.0)[:-4] for name in names]
        self._names, self._heads = given, heads

    def messages(self, names: tuple[str, ...], values: np.ndarray) -> list[bytes]:
        """The frame's messages; VMC ends with one /VMC/Ext/Blend/Apply."""
        if names != self._names:
            self._build(tuple(names))
        data = np.asarray(values, ">f4").tobytes()
        if self.single:
            return [self._heads[0] + data]
        out = [head + data[4 * i:4 * i + 4] for i, head in enumerate(self._heads)]
        if self.protocol == "vmc":
            out.append(_VMC_APPLY_MESSAGE)
        return out


def bundles(messages: list[bytes], max_datagram: int) -> list[bytes]:
    """Pack messages into immediate bundles, each at most `max_datagram` bytes (0 = one bundle)."""
    groups: list[list[bytes]] = [[]]
    size = _BUNDLE_HEADER
    for msg in messages:
        needed = _ELEMENT_HEADER + len(msg)
        if max_datagram and groups[-1] and size + needed > max_datagram:
            groups.append([])
            size = _BUNDLE_HEADER
        groups[-1].append(msg)
        size += needed
    return [_BUNDLE_START + b"".join(struct.pack(">i", len(m)) + m for m in group) for group in groups]


class OscSink(Sink):
    """Sends weights over OSC/UDP: `vmc` (VSeeFace, Warudo, VNyan) or `arkit` addresses.

    vmc: per frame one bundle of `/VMC/Ext/OK` and `/VMC/Ext/T` (`status`), `/VMC/Ext/Bone/Pos`
    for Head (`head`; with `neck` Neck and Head share the rotation half and half) and
    LeftEye/RightEye (`eyes`) in Unity's axes, then `/VMC/Ext/Blend/Val` (name, float) per
    shape and a final `/VMC/Ext/Blend/Apply`. No face (or a NaN pose): OK says tracking 0 and
    no bones are sent. arkit: `{prefix}/{name}` (float) per shape, or with `single: true` one
    `{prefix}` message with every value in the upstream order, plus `{prefix}/headYaw`,
    headPitch, headRoll, leftEyeYaw, ... in degrees when known. Names go out in `name_case`.
    `bundle: false` sends each message as its own datagram; `max_datagram` splits bundles
    (Apply stays last). A refused target (nothing listens: the host's ICMP answer, seen through a
    connected socket) or an unreachable one is a counted error, never fatal.
    """

    type_name = "sink.osc"
    chainable = True   # cheap, never blocks: may run on the thread of the node before it
    inputs = {"weights": Input(WEIGHTS, "the weights to send")}
    config_schema = Schema(
        host=Field(str, "127.0.0.1", "receiver host"),
        port=Field(int, 0, "receiver UDP port; 0 = the protocol's default (vmc 39539, arkit 9000)",
                   min=0, max=65535),
        protocol=Field(str, "vmc", "vmc or arkit", choices=("vmc", "arkit")),
        prefix=Field(str, "/face", "arkit: address prefix"),
        single=Field(bool, False, "arkit: one message at `prefix` carrying all values"),
        bundle=Field(bool, True, "one OSC bundle per frame (false: one datagram per message)"),
        max_datagram=Field(int, 0, "split bundles above this many bytes (e.g. 1400 off-host); 0 = never",
                           min=0),
        name_case=Field(str, "keep", "shape names as given (keep), lower, upper, pascal (EyeBlinkLeft) or "
                                     "camel (eyeBlinkLeft); VMC receivers match names case-sensitively",
                        choices=NAME_CASES),
        head=Field(bool, True, "send the head rotation (vmc: Head bone; arkit: headYaw/Pitch/Roll)"),
        neck=Field(bool, False, "vmc: also a Neck bone, sharing the head rotation half and half"),
        eyes=Field(bool, True, "send the eye rotations (vmc: LeftEye/RightEye bones; arkit: *EyeYaw/Pitch)"),
        status=Field(bool, True, "vmc: /VMC/Ext/OK and /VMC/Ext/T every frame"),
        avatar=Field(str, "", "vmc: your avatar (.vrm or .glb): bones are sent at its rest positions; "
                              "'' = a standard humanoid's", file="read"),
    )

    @classmethod
    def check_config(cls, config) -> None:
        prefix = config.prefix
        if not prefix.startswith("/") or prefix.endswith("/") or _OSC_FORBIDDEN.search(prefix.replace("/", "")):
            raise ConfigError("prefix", f"expected an OSC address such as /face, found {prefix!r}")
        if config.max_datagram and config.max_datagram < 64:
            raise ConfigError("max_datagram", f"expected 0 or at least 64 bytes, found {config.max_datagram}")

    def open(self, ctx):
        super().open(ctx)
        cfg = self.config
        port = cfg.port or DEFAULT_PORTS[cfg.protocol]
        self.peer = UdpPeer.to(cfg.host, port, blocking=True)
        self.address = self.peer.address
        self.encoder = FrameEncoder(cfg.protocol, cfg.prefix, cfg.single, cfg.name_case)
        self.rest = dict(STANDARD)
        if cfg.protocol == "vmc" and (cfg.head or cfg.eyes):
            if cfg.avatar:
                try:
                    self.rest, note = rest_positions(cfg.avatar)
                except (RigError, AvatarError) as exc:
                    raise NodeError(f"config 'avatar': {exc}") from None
            else:
                note = "bone rest positions of a standard humanoid (set avatar: to your .vrm for its own)"
            log.info("sink '%s': %s", self.id, note)
        self.sent = 0
        self._t0: float | None = None

    def head_messages(self, weights, t: float) -> list[bytes]:
        """The frame's status, pose and gaze messages (none of them ever carries a NaN)."""
        cfg = self.config
        face = bool(weights.face)
        pose = weights.pose if face and cfg.head and usable_pose(weights.pose) else None
        gaze = weights.gaze if face and cfg.eyes and usable_gaze(weights.gaze) else None
        out: list[bytes] = []
        if cfg.protocol == "arkit":
            if pose is not None:
                angles = (pose.yaw, pose.pitch, pose.roll)
                out += [message(f"{cfg.prefix}/{n}", float(v)) for n, v in zip(ARKIT_HEAD, angles)]
            if gaze is not None:
                out += [message(f"{cfg.prefix}/{n}", float(v)) for n, v in zip(ARKIT_EYES, gaze.as_tuple())]
            return out
        if cfg.status:
            if self._t0 is None:
                self._t0 = t
            tracking = face and (weights.pose is None or usable_pose(weights.pose))  # NaN pose: lost
            out += [_VMC_OK[tracking], _VMC_TIME_HEAD + struct.pack(">f", t - self._t0)]
        rest = self.rest
        if pose is not None:
            head = to_unity(pose.rotation)
            if cfg.neck:
                half = fraction(head, 0.5)
                out += [bone("Neck", half, rest["Neck"]), bone("Head", half, rest["Head"])]
            else:
                out.append(bone("Head", head, rest["Head"]))
        if gaze is not None:
            out += [bone("LeftEye", to_unity(eye_rotation(gaze.left_yaw, gaze.left_pitch)), rest["LeftEye"]),
                    bone("RightEye", to_unity(eye_rotation(gaze.right_yaw, gaze.right_pitch)), rest["RightEye"])]
        return out

    def datagrams(self, weights, t: float = 0.0) -> list[bytes]:
        """The datagrams for one frame of weights captured at `t` (seconds)."""
        cfg = self.config
        messages = self.encoder.messages(weights.names, weights.values)
        extra = self.head_messages(weights, t)
        if extra:
            # vmc: status and bones first, so /VMC/Ext/Blend/Apply stays the frame's last message
            messages = extra + messages if cfg.protocol == "vmc" else messages + extra
        if not cfg.bundle:
            return messages
        return bundles(messages, cfg.max_datagram)

    def process(self, packets):
        packet = packets["weights"]
        for datagram in self.datagrams(packet.value, packet.t):
            self.peer.send(datagram)  # OSError (TargetRefused, unreachable) -> counted error, frame lost
        self.sent += 1

    def close(self):
        peer = getattr(self, "peer", None)
        if peer is not None:
            peer.close()
            log.info("sink '%s': sent %d frames to %s%s", self.id, self.sent, describe(self.address),
                     f" ({peer.refusals})" if peer.refused else "")
