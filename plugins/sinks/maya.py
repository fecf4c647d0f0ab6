"""sink.maya: sets (or keys) a blendShape node's weights in Autodesk Maya through its command port."""

from __future__ import annotations

import logging
import time

from facegraph.engine import ConfigError, Field, Input, Schema, Sink
from facegraph.engine.errors import FatalNodeError
from facegraph.values.ports import WEIGHTS
from facegraph.plugins.sinks.head import usable_pose
from facegraph.plugins.net.maya_port import (SENTINEL, CommandPort, MayaUnavailable, pack_commands, valid_attr,
                                             valid_node, weight_calls)

log = logging.getLogger("facegraph")


class MayaError(RuntimeError):
    """Maya ran a command and answered with an error text."""


MAX_SENDS = 3   # offline: attempts at one frame on connections that open but never answer


class MayaSink(Sink):
    """Drives a blendShape node in Maya over its command port (sourceType="python").

    In Maya: cmds.commandPort(name="127.0.0.1:7001", sourceType="python"). One command per frame
    sets every weight (`cmds.setAttr`), or keys it at frame seq + frame_offset with
    `keyframe: true`; commands longer than `buffer_size` are split. Each reply is read; a Maya
    error is logged with its command. Only names matching a strict identifier pattern and
    finite floats are ever sent (`aliases` maps rig names to weight aliases). When Maya is
    down: reconnect with backoff; live mode drops frames meanwhile (counted errors), offline
    mode waits and loses nothing. With `head` set to a transform's name, the head pose goes to
    its rotateX/Y/Z in degrees (Maya's default unit and xyz order: rotateX = pitch, down > 0;
    rotateY = yaw, toward the subject's left > 0; rotateZ = roll) for a head facing +z; frames
    without a face or with a NaN pose leave it where it is.
    """

    type_name = "sink.maya"
    inputs = {"weights": Input(WEIGHTS, "the weights to set")}
    config_schema = Schema(
        host=Field(str, "127.0.0.1", "Maya's host"),
        port=Field(int, 7001, "Maya's command port", min=1, max=65535),
        blendshape=Field(str, doc="the blendShape node (e.g. blendShape1, ns:face_bs)"),
        aliases=Field(dict, {}, "rig name -> Maya weight alias (or w[i]); other names are sent as they are"),
        keyframe=Field(bool, False, "set keys at frame seq + frame_offset instead of setting values"),
        frame_offset=Field(int, 0, "added to seq to get the key's frame"),
        buffer_size=Field(int, 4096, "the port's bufferSize (Maya's default 4096); longer commands are split",
                          min=256),
        reply_timeout=Field(float, 5.0, "seconds to wait for Maya's reply before reconnecting", min=0.1),
        retry_max=Field(float, 5.0, "longest wait between reconnect attempts, seconds", min=0.05),
        head=Field(str, "", "a transform to set (or key) the head rotation on, e.g. head_ctrl; empty = none"),
    )

    @classmethod
    def check_config(cls, config) -> None:
        if not valid_node(config.blendshape):
            raise ConfigError("blendshape", f"expected a Maya node name such as blendShape1 or ns:face_bs, "
                                            f"found {config.blendshape!r}")
        for rig_name, alias in config.aliases.items():
            if not isinstance(alias, str) or not valid_attr(alias):
                raise ConfigError(f"aliases.{rig_name}", f"expected a Maya attribute name (letters, digits, _; "
                                                         f"or w[i]), found {alias!r}")
        if config.head and not valid_node(config.head):
            raise ConfigError("head", f"expected a Maya transform name such as head_ctrl or |rig|ns:head, "
                                      f"found {config.head!r}")

    def open(self, ctx):
        super().open(ctx)
        cfg = self.config
        self.live = ctx.mode == "live"
        self.port = CommandPort(cfg.host, cfg.port, cfg.reply_timeout, connect_timeout=min(1.0, cfg.reply_timeout))
        self._attrs: dict[tuple[str, ...], list[str]] = {}
        self._seen_errors: set[str] = set()
        self.sent = self.dropped = 0
        self._backoff = 0.0
        self._next_attempt = 0.0
        self._down_since: float | None = None
        try:
            self.port.connect()
        except MayaUnavailable as exc:
            self._went_down(exc, at_start=True)

    # --- names and commands ------------------------------------------------------------------
    def _attributes(self, names: tuple[str, ...]) -> list[str]:
        attrs = self._attrs.get(names)
        if attrs is None:
            attrs = [self.config.aliases.get(n, n) for n in names]
            bad = [n for n, a in zip(names, attrs) if not valid_attr(a)]
            if bad:
                raise ValueError(f"names not valid as Maya attributes (map them with `aliases`): "
                                 f"{', '.join(repr(b) for b in bad[:5])}")
            self._attrs[names] = attrs
        return attrs

    def commands(self, weights, seq: int) -> list[str]:
        """The command texts for one frame; raises ValueError for bad names or NaN/inf."""
        cfg = self.config
        key_time = seq + cfg.frame_offset if cfg.keyframe else None
        calls = weight_calls(cfg.blendshape, self._attributes(weights.names), weights.values.tolist(), key_time)
        pose = weights.pose
        if cfg.head and weights.face and usable_pose(pose):
            calls += weight_calls(cfg.head, ("rotateX", "rotateY", "rotateZ"), (pose.pitch, pose.yaw, pose.roll),
                                  key_time)
        return pack_commands(calls, cfg.buffer_size)

    # --- connection state --------------------------------------------------------------------
    def _went_down(self, exc: Exception, at_start: bool = False) -> None:
        if self._down_since is None:
            self._down_since = time.monotonic()
            what = "dropping frames" if self.live else "holding frames"
            log.warning("sink '%s': Maya command port %s:%d unavailable (%s); reconnecting with backoff, %s "
                        "until it is back%s", self.id, self.config.host, self.config.port, exc, what,
                        " (in Maya: cmds.commandPort(name=\"127.0.0.1:%d\", sourceType=\"python\"))"
                        % self.config.port if at_start else "")
        self._backoff = min(self.config.retry_max, max(0.05, self._backoff * 2))
        self._next_attempt = time.monotonic() + self._backoff

    def _reconnect(self) -> bool:
        try:
            self.port.connect()
        except MayaUnavailable as exc:
            self._went_down(exc)
            return False
        if self._down_since is not None:
            log.warning("sink '%s': Maya is back after %.1f s (%d frames dropped meanwhile)", self.id,
                        time.monotonic() - self._down_since, self.dropped)
        self._down_since, self._backoff = None, 0.0
        return True

    def _send_frame(self, commands: list[str], seq: int) -> None:
        for command in commands:
            reply = self.port.execute(command)
            if reply not in (SENTINEL, ""):  # "" = a port opened with noreturn
                if reply not in self._seen_errors:
                    self._seen_errors.add(reply)
                    log.error("sink '%s': Maya error: %s; command: %s", self.id, reply, command)
                self.ctx.count_error(MayaError(f"{reply}; command: {command[:200]}"), seq)

    def process(self, packets):
        packet = packets["weights"]
        commands = self.commands(packet.value, packet.seq)
        failed_sends = 0
        while True:
            if not self.port.connected:
                if self.live:
                    if time.monotonic() < self._next_attempt or not self._reconnect():
                        self.dropped += 1
                        raise MayaUnavailable("frame dropped: Maya is unreachable")
                else:
                    while not self._reconnect():
                        if not self.ctx.sleep(self._backoff):
                            raise MayaUnavailable("stopped while waiting for Maya; frame not sent")
            try:
                self._send_frame(commands, packet.seq)
                self.sent += 1
                return
            except MayaUnavailable as exc:
                self._went_down(exc)
                if self.live:
                    self.dropped += 1
                    raise
                failed_sends += 1
                if failed_sends >= MAX_SENDS:   # it connects but does not answer: resending forever helps no one
                    raise FatalNodeError(f"Maya accepted {MAX_SENDS} connections but did not answer frame "
                                         f"{packet.seq} within reply_timeout {self.config.reply_timeout} s "
                                         f"({exc}); raise reply_timeout if Maya is busy") from None
                # offline: resend the whole frame after reconnecting (setAttr/setKeyframe are idempotent)

    def close(self):
        port = getattr(self, "port", None)
        if port is not None:
            port.close()
            log.info("sink '%s': %d frames sent to Maya, %d dropped", self.id, self.sent, self.dropped)
