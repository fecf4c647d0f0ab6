"""sink.ifacialmocap: facegraph plays the iFacialMocap iPhone app; VSeeFace, VMagicMirror, Warudo, VNyan read it.

The protocol (www.ifacialmocap.com/for-developer): a receiver sends the text
`iFacialMocap_sahuasouryya9218sauhuiayeta91555dy3719` by UDP to port 49983 of the "phone"; the
phone then streams one text datagram per frame to port 49983 of the requester:

    name-value|name-value|...|=head#rx,ry,rz,tx,ty,tz|rightEye#rx,ry,rz|leftEye#rx,ry,rz|

with ARKit's 52 names (the sided ones with `_L`/`_R`: eyeBlink_L, mouthSmile_R; jawLeft and
mouthLeft are directions and keep their name), values integers 0-100, angles in degrees. A
request ending in `|sendDataVersion=v2` asks for `name&value` instead of `name-value`.
"""

from __future__ import annotations

import ipaddress
import logging
import socket

import numpy as np

from facegraph.engine import ConfigError, Field, Input, NodeError, Schema, Sink
from facegraph.values.ports import WEIGHTS

from facegraph.plugins.net.udp_peer import TargetRefused, UdpPeer, describe

from facegraph.plugins.sinks.head import usable_gaze, usable_pose
from facegraph.plugins.sinks.livelink import SHAPES, UDP_NAMES

log = logging.getLogger("facegraph")

REQUEST = "iFacialMocap_sahuasouryya9218sauhuiayeta91555dy3719"
REQUEST_V2 = REQUEST + "|sendDataVersion=v2"
REQUEST_TCP = "iFacialMocap_UDPTCP_sahuasouryya9218sauhuiayeta91555dy3719"
PORT = 49983
MAX_CLIENTS = 8
_DIRECTIONS = {"jawLeft", "jawRight", "mouthLeft", "mouthRight"}


def wire_name(arkit: str) -> str:
    """eyeBlinkLeft -> eyeBlink_L, mouthSmileRight -> mouthSmile_R; jawLeft, mouthRight unchanged."""
    if arkit not in _DIRECTIONS:
        if arkit.endswith("Left"):
            return arkit[:-4] + "_L"
        if arkit.endswith("Right"):
            return arkit[:-5] + "_R"
    return arkit


ARKIT_NAMES = tuple(n[:1].lower() + n[1:] for n in UDP_NAMES[:SHAPES])   # eyeBlinkLeft ... tongueOut
WIRE_NAMES = tuple(wire_name(n) for n in ARKIT_NAMES)


def parse_request(data: bytes) -> str | None:
    """The value separator a request asks for ('-' or '&'), 'tcp' for the TCP variant, None if malformed."""
    try:
        text = data.decode("utf-8").strip().strip("\x00")
    except UnicodeDecodeError:
        return None
    if text == REQUEST:
        return "-"
    if text == REQUEST_V2:
        return "&"
    if text.startswith(REQUEST_TCP):
        return "tcp"
    return None


def _num(value: float) -> str:
    return f"{value:.6f}".rstrip("0").rstrip(".") if value else "0"


class IFacialMocapEncoder:
    """Text datagrams from weights: names looked up once per names tuple, values as 0-100 ints."""

    def __init__(self, head: bool = True, eyes: bool = True):
        self.head, self.eyes = head, eyes
        self._names: tuple[str, ...] | None = None
        self._slots = np.zeros(0, np.int64)
        self._keep = np.zeros(0, bool)
        self.unmapped: list[str] = []

    def _map(self, names: tuple[str, ...]) -> None:
        by_lower = {n.lower(): i for i, n in enumerate(ARKIT_NAMES)}
        slots = [by_lower.get(n.lower(), -1) for n in names]
        self._slots = np.array([s for s in slots if s >= 0], np.int64)
        self._keep = np.array([s >= 0 for s in slots], bool)
        self.unmapped = [n for n, s in zip(names, slots) if s < 0]
        self._names = names

    def text(self, weights, separator: str = "-") -> str | None:
        """The frame's text, or None for "no face" (no face, or a NaN value, pose or gaze)."""
        if not weights.face:
            return None
        if weights.names != self._names:
            self._map(tuple(weights.names))
        values = np.zeros(SHAPES, np.float64)
        values[self._slots] = weights.values[self._keep]
        if not np.isfinite(values).all():
            return None
        pose, gaze = weights.pose, weights.gaze
        if (pose is not None and not usable_pose(pose)) or (gaze is not None and not usable_gaze(gaze)):
            return None
        ints = np.rint(np.clip(values, 0.0, 1.0) * 100).astype(int).tolist()
        parts = [f"{n}{separator}{v}" for n, v in zip(WIRE_NAMES, ints)]
        # The =head#, rightEye# and leftEye# fields are always there (receivers split at the one '='):
        # zeros when the angles are turned off or not known.
        if self.head and pose is not None:
            t = [float(v) / 100.0 for v in pose.translation]   # cm -> m, camera axes
            head = [pose.pitch, pose.yaw, pose.roll, *t]
        else:
            head = [0.0] * 6
        g = gaze if self.eyes else None
        right = (g.right_pitch, g.right_yaw, 0.0) if g is not None else (0.0, 0.0, 0.0)
        left = (g.left_pitch, g.left_yaw, 0.0) if g is not None else (0.0, 0.0, 0.0)
        parts.append("=head#" + ",".join(_num(v) for v in head))
        parts.append("rightEye#" + ",".join(_num(v) for v in right))
        parts.append("leftEye#" + ",".join(_num(v) for v in left))
        return "|".join(parts) + "|"


class IFacialMocapSink(Sink):
    """Answers iFacialMocap requests on UDP `port` (49983) and streams the frames to each requester.

    Receivers (VSeeFace, VMagicMirror, Warudo, VNyan, vpuppr) are told the "iPhone's" IP address:
    facegraph's machine. Each request (the app's text) makes the sender stream to the requester's
    address at `reply_port` (49983, the app's; 0 = the request's source port); a new request from
    the same address (a restarted receiver) replaces the old one, at most 8 receivers; newcomers
    never evict one. `allow` limits who may ask (networks such as 192.168.1.0/24). Each receiver
    gets its own connected socket, so a receiver whose port closes (the host answers "port
    unreachable") is dropped until it asks again: a forged request naming a machine that does not
    run a receiver costs that machine one frame, not an endless stream. Values
    are the ARKit names matched case-insensitively, as 0-100 integers (missing ones 0); the head
    and eye angles in degrees from the pose and gaze. No face, or a NaN: nothing is sent (what
    the app does when it loses the face). At most `rate` frames/s (0 = every frame). Non-blocking:
    a full buffer drops the frame (counted); a malformed request is logged once and ignored.
    """

    type_name = "sink.ifacialmocap"
    chainable = True   # cheap, never blocks: may run on the thread of the node before it
    inputs = {"weights": Input(WEIGHTS, "the weights to send (ARKit names)")}
    config_schema = Schema(
        port=Field(int, PORT, "UDP port to listen on for receivers' requests (the app's 49983)", min=1, max=65535),
        bind=Field(str, "127.0.0.1", "address to listen on; 0.0.0.0 for receivers on other machines"),
        reply_port=Field(int, PORT, "port of the requester to stream to (the app's 49983); 0 = the request's "
                                    "source port", min=0, max=65535),
        allow=Field(list, [], "hosts or networks that may ask for the stream (e.g. 192.168.1.0/24); "
                             "[] = any host that can reach `bind`", items=str),
        rate=Field(float, 60.0, "most frames per second sent (the app sends 60); 0 = every frame", min=0),
        head=Field(bool, True, "=head# from the pose (pitch, yaw, roll in degrees, position in m); false = zeros"),
        eyes=Field(bool, True, "rightEye#/leftEye# from the gaze (pitch, yaw, 0 in degrees); false = zeros"),
    )

    @classmethod
    def check_config(cls, config) -> None:
        try:
            ipaddress.ip_address(config.bind)
        except ValueError:
            raise ConfigError("bind", f"expected an IP address such as 127.0.0.1 or 0.0.0.0, "
                                      f"found {config.bind!r}") from None
        for entry in config.allow:
            try:
                ipaddress.ip_network(entry, strict=False)
            except ValueError:
                raise ConfigError("allow", f"expected hosts or networks such as 192.168.1.20 or 192.168.1.0/24, "
                                           f"found {entry!r}") from None

    def open(self, ctx):
        super().open(ctx)
        cfg = self.config
        family = socket.AF_INET6 if ":" in cfg.bind else socket.AF_INET
        self.sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            self.sock.bind((cfg.bind, cfg.port))
        except OSError as exc:
            self.sock.close()
            raise NodeError(f"config 'port': cannot listen on {cfg.bind}:{cfg.port}: {exc.strerror}") from None
        self.sock.setblocking(False)
        self.address = self.sock.getsockname()
        self.allowed = [ipaddress.ip_network(entry, strict=False) for entry in cfg.allow]
        if not ipaddress.ip_address(cfg.bind).is_loopback and not self.allowed:
            log.warning("sink '%s': listening on %s:%d: any machine that can reach it may request the face "
                        "stream (set allow: to name the receivers' hosts)", self.id, cfg.bind, self.address[1])
        self.encoder = IFacialMocapEncoder(cfg.head, cfg.eyes)
        self.clients: dict[str, tuple[UdpPeer, str]] = {}   # host -> (its connected socket, separator)
        self.sent = self.dropped = self.skipped = self.ignored = self.refused = 0
        self._logged_bad = self._logged_tcp = self._logged_self = self._logged_full = False
        self._logged_stranger = self._logged_route = False
        self._warned: set[tuple[str, ...]] = set()
        self._last_t: float | None = None

    def poll_requests(self) -> None:
        """Read every pending request datagram without blocking."""
        for _ in range(64):
            try:
                data, peer = self.sock.recvfrom(2048)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:   # e.g. ICMP port unreachable reported on Windows; nothing to read
                return
            kind = parse_request(data)
            if kind in ("-", "&") and not self.may_ask(peer[0]):
                self.ignored += 1
                if not self._logged_stranger:
                    self._logged_stranger = True
                    log.warning("sink '%s': ignoring a request from %s, which `allow` does not name (further "
                                "ones are ignored silently)", self.id, peer[0])
                continue
            if kind in ("-", "&"):
                host = peer[0]
                target = (host, self.config.reply_port or peer[1], *peer[2:])
                if target[:2] == self.address[:2]:
                    # our own listening address: the stream would come back to us as requests
                    if not self._logged_self:
                        self._logged_self = True
                        log.warning("sink '%s': a receiver on this machine asked for the stream at %s:%d, "
                                    "where facegraph itself listens; two programs cannot both use port %d here "
                                    "(set reply_port, or run the receiver on another machine); ignored",
                                    self.id, host, target[1], target[1])
                    self.ignored += 1
                    continue
                if host not in self.clients:
                    if len(self.clients) >= MAX_CLIENTS:
                        # full: a newcomer never takes a receiver's place (8 strangers' requests evicted the
                        # real receiver); it waits until facegraph is restarted or a receiver's host asks anew
                        self.ignored += 1
                        if not self._logged_full:
                            self._logged_full = True
                            log.warning("sink '%s': already streaming to %d receivers; ignoring %s (and further "
                                        "newcomers, silently)", self.id, MAX_CLIENTS, host)
                        continue
                    log.info("sink '%s': streaming to %s (%s)", self.id, describe(target),
                             "v2 name&value" if kind == "&" else "name-value")
                current = self.clients.get(host)
                if current is not None and current[0].address == target:
                    self.clients[host] = (current[0], kind)   # the same receiver asking again
                    continue
                self._forget(host)
                try:
                    self.clients[host] = (UdpPeer(self.sock.family, target), kind)
                except NodeError as exc:   # e.g. no route to the requester's address
                    self.ignored += 1
                    if not self._logged_route:
                        self._logged_route = True
                        log.warning("sink '%s': ignoring a request from %s: %s (further ones silently)",
                                    self.id, host, exc)
                continue
            self.ignored += 1
            if kind == "tcp":
                if not self._logged_tcp:
                    self._logged_tcp = True
                    log.warning("sink '%s': %s asked for the TCP stream; facegraph streams UDP only (choose UDP "
                                "in the receiver); ignored", self.id, peer[0])
            elif not self._logged_bad:
                self._logged_bad = True
                log.warning("sink '%s': ignoring a malformed request from %s:%d (%r); expected %r "
                            "(further ones are ignored silently)", self.id, peer[0], peer[1], data[:60], REQUEST)

    def may_ask(self, host: str) -> bool:
        """Whether `allow` lets `host` request the stream (an empty list lets anyone)."""
        if not self.allowed:
            return True
        address = ipaddress.ip_address(host.split("%")[0])
        if address.version == 6 and address.ipv4_mapped:
            address = address.ipv4_mapped
        return any(address in network for network in self.allowed)

    def _forget(self, host: str) -> None:
        client = self.clients.pop(host, None)
        if client is not None:
            self.refused += client[0].refused
            client[0].close()

    def process(self, packets):
        self.poll_requests()
        packet = packets["weights"]
        if not self.clients:
            return
        rate = self.config.rate
        if rate and self._last_t is not None and packet.t - self._last_t < 0.9 / rate:
            self.skipped += 1
            return
        weights = packet.value
        texts: dict[str, bytes] = {}
        for host, (client, separator) in list(self.clients.items()):
            if separator not in texts:
                text = self.encoder.text(weights, separator)
                if text is None:
                    return
                texts[separator] = text.encode("ascii")
            try:
                client.send(texts[separator])
            except TargetRefused:
                # its port is closed (the receiver quit, or the request was forged): stop until it asks again
                log.info("sink '%s': stopped streaming to %s: nothing listens there any more (it gets the "
                         "stream again when it asks)", self.id, describe(client.address))
                self._forget(host)
            except OSError as exc:   # BlockingIOError: buffer full; unreachable: drop, keep going
                self.dropped += 1
                self.ctx.count_error(exc, packet.seq)
        self._last_t = packet.t
        self.sent += 1
        if self.encoder.unmapped and weights.names not in self._warned:
            self._warned.add(weights.names)
            log.warning("sink '%s': %d names are not ARKit blendshapes and are left out: %s", self.id,
                        len(self.encoder.unmapped), ", ".join(self.encoder.unmapped[:10]))

    def close(self):
        sock = getattr(self, "sock", None)
        if sock is not None:
            receivers = len(self.clients)
            for host in list(self.clients):
                self._forget(host)
            sock.close()
            log.info("sink '%s': sent %d frames to %d receivers (%d dropped, %d refused, %d over the rate, "
                     "%d requests ignored)", self.id, self.sent, receivers, self.dropped, self.refused,
                     self.skipped, self.ignored)
