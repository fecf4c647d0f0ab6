"""sink.vtubestudio: VTube Studio's default tracking parameters through its plugin API (WebSocket).

Each frame becomes one InjectParameterDataRequest (mode "set") with FaceAngleX/Y/Z,
FacePositionX/Y/Z, MouthOpen, MouthSmile, MouthX, EyeOpenLeft/Right, EyeLeftX/Y, EyeRightX/Y,
Brows, BrowLeftY/BrowRightY and CheekPuff, computed from the ARKit-named scores the weights carry
(names matched case-insensitively; a missing name reads 0) and from their pose and gaze. The
formulas are in `parameters()` and in docs/io.md. A frame without a face, or with a NaN score,
pose or gaze, goes out with faceFound false and every parameter at its rest value.

The socket work runs on a helper thread: `process` only leaves the frame in a one-frame mailbox
(latest wins; a frame replaced before it was sent is counted in `dropped`), so a slow, absent or
restarting VTube Studio never holds up the graph.
"""

from __future__ import annotations

import json
import logging
import math
import re
import threading
import time
from pathlib import Path

from facegraph.engine import ConfigError, Field, Input, NodeError, Schema, Sink
from facegraph.values.ports import WEIGHTS
from facegraph.engine.user_dirs import platform_dir
from facegraph.plugins.net.latest_slot import LatestSlot
from facegraph.plugins.net.vtubestudio_api import (REQUIRES_AUTHENTICATION, TOKEN_DENIED, Session, TokenStore,
                                                   VtsApiError, VtsAuthError, VtsUnavailable)

from facegraph.plugins.sinks.head import usable_gaze, usable_pose

log = logging.getLogger("facegraph")

# VTube Studio's ranges of its default input parameters (what its parameter mappings expect)
RANGES: dict[str, tuple[float, float]] = {
    "FaceAngleX": (-30.0, 30.0), "FaceAngleY": (-30.0, 30.0), "FaceAngleZ": (-90.0, 90.0),
    "FacePositionX": (-10.0, 10.0), "FacePositionY": (-10.0, 10.0), "FacePositionZ": (-10.0, 10.0),
    "MouthOpen": (0.0, 1.0), "MouthSmile": (0.0, 1.0), "MouthX": (-1.0, 1.0),
    "EyeOpenLeft": (0.0, 1.0), "EyeOpenRight": (0.0, 1.0),
    "EyeLeftX": (-1.0, 1.0), "EyeLeftY": (-1.0, 1.0), "EyeRightX": (-1.0, 1.0), "EyeRightY": (-1.0, 1.0),
    "Brows": (0.0, 1.0), "BrowLeftY": (0.0, 1.0), "BrowRightY": (0.0, 1.0), "CheekPuff": (0.0, 1.0),
}
PARAMETERS = tuple(RANGES)
# The values of a face at rest (sent with faceFound false when there is no usable face)
REST: dict[str, float] = {**dict.fromkeys(PARAMETERS, 0.0), "MouthSmile": 0.5, "EyeOpenLeft": 1.0,
                          "EyeOpenRight": 1.0, "Brows": 0.5, "BrowLeftY": 0.5, "BrowRightY": 0.5}
GAZE_YAW_RANGE, GAZE_PITCH_RANGE = 30.0, 25.0   # degrees that make EyeX/EyeY 1 (mappers/gaze.py's ranges)
SCORES = ("jawOpen", "mouthClose", "mouthSmileLeft", "mouthSmileRight", "mouthFrownLeft", "mouthFrownRight",
          "mouthLeft", "mouthRight", "eyeBlinkLeft", "eyeBlinkRight", "eyeWideLeft", "eyeWideRight",
          "browInnerUp", "browOuterUpLeft", "browOuterUpRight", "browDownLeft", "browDownRight", "cheekPuff")
_PLUGIN_TEXT = re.compile(r"^[ -~]{3,32}$")  # the API: 3-32 characters; printable ASCII keeps it portable


def default_token_file() -> Path:
    """Where the token lives unless `token_file` says otherwise: the user's facegraph data folder."""
    return platform_dir("data") / "vtubestudio-token.json"


def _clamp(name: str, value: float) -> float:
    low, high = RANGES[name]
    return low if value < low else high if value > high else value


class ScoreReader:
    """The SCORES of a Weights, by lower-cased name, with the positions cached per names tuple."""

    def __init__(self) -> None:
        self._names: tuple[str, ...] | None = None
        self._slots: list[int | None] = []

    def __call__(self, weights) -> dict[str, float] | None:
        if weights.names != self._names:
            position = {n.lower(): i for i, n in enumerate(weights.names)}
            self._names, self._slots = weights.names, [position.get(s.lower()) for s in SCORES]
        values = weights.values.tolist()
        scores = {s: (values[i] if i is not None else 0.0) for s, i in zip(SCORES, self._slots)}
        return scores if all(math.isfinite(v) for v in scores.values()) else None


def parameters(weights, scores: dict[str, float] | None, neutral_distance: float = 50.0) -> tuple[bool, dict]:
    """(faceFound, {parameter: value}) for one frame; every value finite and inside RANGES."""
    pose = weights.pose
    if not weights.face or scores is None or (pose is not None and not usable_pose(pose)) \
            or (weights.gaze is not None and not usable_gaze(weights.gaze)):
        return False, dict(REST)
    s = scores
    out = dict(REST)
    if pose is not None:
        x, y, z = (float(v) for v in pose.translation)
        # Live2D's ParamAngleX and ParamAngleZ are both "+ toward the screen's right" (Cubism standard
        # parameters): + yaw (the subject's left) turns the model to its own left, and a tilt toward the
        # subject's left shoulder is - roll, so Z takes -roll: the model turns and tilts to the same side
        # as the performer (filter.mirror before the sink makes both a mirror image). Tested on renders.
        out.update(FaceAngleX=pose.yaw, FaceAngleY=-pose.pitch, FaceAngleZ=-pose.roll,
                   FacePositionX=x, FacePositionY=y, FacePositionZ=neutral_distance - abs(z))
    gaze = weights.gaze
    if gaze is not None:
        out.update(EyeLeftX=gaze.left_yaw / GAZE_YAW_RANGE, EyeLeftY=-gaze.left_pitch / GAZE_PITCH_RANGE,
                   EyeRightX=gaze.right_yaw / GAZE_YAW_RANGE, EyeRightY=-gaze.right_pitch / GAZE_PITCH_RANGE)
    smile = (s["mouthSmileLeft"] + s["mouthSmileRight"]) / 2 - (s["mouthFrownLeft"] + s["mouthFrownRight"]) / 2
    brow_left = max(s["browInnerUp"], s["browOuterUpLeft"]) - s["browDownLeft"]
    brow_right = max(s["browInnerUp"], s["browOuterUpRight"]) - s["browDownRight"]
    out.update(
        MouthOpen=s["jawOpen"] - s["mouthClose"],
        MouthSmile=0.5 + 0.5 * smile,
        MouthX=s["mouthLeft"] - s["mouthRight"],
        EyeOpenLeft=1.0 - s["eyeBlinkLeft"] + 0.5 * s["eyeWideLeft"],
        EyeOpenRight=1.0 - s["eyeBlinkRight"] + 0.5 * s["eyeWideRight"],
        BrowLeftY=0.5 + 0.5 * brow_left,
        BrowRightY=0.5 + 0.5 * brow_right,
        Brows=0.5 + 0.25 * (brow_left + brow_right),
        CheekPuff=s["cheekPuff"],
    )
    values = {name: _clamp(name, float(value)) for name, value in out.items()}
    if not all(math.isfinite(v) for v in values.values()):
        return False, dict(REST)
    return True, values


def inject_data(face_found: bool, values: dict[str, float]) -> dict:
    """The data of one InjectParameterDataRequest."""
    return {"faceFound": face_found, "mode": "set",
            "parameterValues": [{"id": name, "value": round(value, 5)} for name, value in values.items()]}


class VtubeStudioSink(Sink):
    """Drives a Live2D model in VTube Studio through its plugin API (ws://host:8001).

    In VTube Studio: Settings -> "Start API (allow plugins)", port 8001. On the first run VTube
    Studio shows a popup asking to allow the plugin `plugin_name` by `plugin_developer`; the
    token it grants is stored in `token_file` (default: the user's facegraph data folder,
    vtubestudio-token.json, mode 0600), never in the graph, and sent on every connect. A revoked
    token is requested again; after a "Deny" nothing more is asked or sent in that run. Per frame one InjectParameterDataRequest sets VTube Studio's
    default parameters (docs/io.md has the formula of each); no face or a NaN anywhere sends
    faceFound false with the rest values. Sending happens on a helper thread with a one-frame
    queue (latest wins, replaced frames counted as dropped), at most `rate` frames per second;
    when VTube Studio is closed or restarts the sink reconnects with backoff (up to `retry_max`
    seconds), logging once per outage. A malformed message from VTube Studio is logged once per
    kind and ignored.
    """

    type_name = "sink.vtubestudio"
    inputs = {"weights": Input(WEIGHTS, "ARKit-named weights with pose and gaze (mapper.rename preset arkit)")}
    config_schema = Schema(
        host=Field(str, "127.0.0.1", "VTube Studio's host"),
        port=Field(int, 8001, "VTube Studio's API port (its settings: Start API, port)", min=1, max=65535),
        plugin_name=Field(str, "facegraph", "plugin name shown in VTube Studio's popup (3-32 characters)"),
        plugin_developer=Field(str, "facegraph", "developer name shown in the popup (3-32 characters)"),
        token_file=Field(str, "", "where the granted token is kept; '' = vtubestudio-token.json in the "
                                  "user's facegraph data folder"),
        rate=Field(float, 60.0, "most frames sent per second (VTube Studio renders at 60); 0 = every frame",
                   min=0),
        neutral_distance=Field(float, 50.0, "face-camera distance (cm) that gives FacePositionZ 0", min=1),
        reply_timeout=Field(float, 2.0, "seconds to wait for an answer before reconnecting", min=0.05),
        approval_timeout=Field(float, 120.0, "seconds to wait for the user to allow the plugin", min=0.05),
        retry_max=Field(float, 5.0, "longest wait between reconnect attempts, seconds", min=0.01),
    )

    @classmethod
    def check_config(cls, config) -> None:
        for key in ("plugin_name", "plugin_developer"):
            value = getattr(config, key)
            if not _PLUGIN_TEXT.fullmatch(value):
                raise ConfigError(key, f"expected 3-32 printable ASCII characters (VTube Studio's limit), "
                                       f"found {value!r}")
        if not config.host or any(c in config.host for c in "/?#@ "):
            raise ConfigError("host", f"expected a host name or address, found {config.host!r}")

    def open(self, ctx):
        super().open(ctx)
        cfg = self.config
        host = f"[{cfg.host}]" if ":" in cfg.host else cfg.host
        self.url = f"ws://{host}:{cfg.port}"
        path = Path(cfg.token_file).expanduser() if cfg.token_file else default_token_file()
        self.session = Session(self.url, cfg.plugin_name, cfg.plugin_developer,
                               TokenStore(path, cfg.plugin_name, cfg.plugin_developer),
                               cfg.reply_timeout, cfg.approval_timeout, self.id)
        self.scores = ScoreReader()
        self.sent = self.dropped = self.reconnects = self.api_errors = 0
        self._slot = LatestSlot()       # its lock also guards `dropped`, counted on both threads
        self._stop = threading.Event()  # also ends a reconnect backoff at once
        self._seen_errors: set[int] = set()
        self._down_since: float | None = None
        self._ever_connected = False
        self.denied = False
        self._failed: Exception | None = None
        self._thread = threading.Thread(target=self._run, name=f"vtubestudio-{self.id}", daemon=True)
        self._thread.start()

    # --- graph thread ----------------------------------------------------------------------------
    def frame_data(self, weights) -> dict:
        """The InjectParameterDataRequest data for one frame of weights."""
        face, values = parameters(weights, self.scores(weights), self.config.neutral_distance)
        return inject_data(face, values)

    def process(self, packets):
        if self._failed is not None:   # the sender thread is gone: the run must not go on sending nothing
            raise NodeError(f"the VTube Studio sender stopped: {type(self._failed).__name__}: {self._failed}")
        data = self.frame_data(packets["weights"].value)
        with self._slot.lock:
            if self.denied or self._slot.put(data):   # denied: nothing goes out; else a replaced frame
                self.dropped += 1

    # --- helper thread ---------------------------------------------------------------------------
    def _went_down(self, exc: Exception, backoff: float) -> float:
        if self._down_since is None:
            self._down_since = time.monotonic()
            hint = "" if self._ever_connected else (" (in VTube Studio: Settings -> Start API, port %d)"
                                                    % self.config.port)
            log.warning("sink '%s': VTube Studio at %s unavailable (%s); reconnecting with backoff, dropping "
                        "frames until it is back%s", self.id, self.url, exc, hint)
        return min(self.config.retry_max, max(0.05, backoff * 2))

    def _connect(self) -> None:
        self.session.connect()
        self.session.authenticate()
        if self._ever_connected:
            self.reconnects += 1
        if self._down_since is not None:
            log.warning("sink '%s': VTube Studio is back after %.1f s (%d frames dropped so far)", self.id,
                        time.monotonic() - self._down_since, self.dropped)
        else:
            log.info("sink '%s': connected to VTube Studio at %s", self.id, self.url)
        self._down_since, self._ever_connected = None, True

    def _run(self) -> None:
        try:
            self._send_loop()
        except Exception as exc:   # a bug or an unforeseen failure: process() ends the run with it
            log.debug("vtubestudio sender", exc_info=True)
            self._failed = exc

    def _send_loop(self) -> None:
        backoff = 0.0
        interval = 1.0 / self.config.rate if self.config.rate else 0.0
        next_send = 0.0
        while True:
            if not self.session.connected:
                if self._stop.is_set():
                    return
                try:
                    self._connect()
                    backoff = 0.0
                except (VtsUnavailable, VtsAuthError) as exc:
                    self.session.close()
                    if isinstance(exc, VtsAuthError) and exc.denied:
                        self._denied(exc)
                        return
                    backoff = self._went_down(exc, backoff)
                    self._discard_pending()
                    self._stop.wait(backoff)
                    continue
            data = self._slot.take(next_send, drain=True)   # closing: the last frame still goes out
            if data is None:
                break
            next_send = time.monotonic() + interval
            try:
                self.session.request("InjectParameterDataRequest", data, prefix="inject")
                self.sent += 1
            except VtsApiError as exc:
                self._api_error(exc)
            except VtsUnavailable as exc:
                self._drop()
                backoff = self._went_down(exc, backoff)

    def _denied(self, exc: VtsAuthError) -> None:
        """The user clicked Deny: no more popups this run; frames are dropped (counted) until close."""
        self.denied = True
        log.error("sink '%s': %s; nothing is sent to VTube Studio in this run (run the graph again to be "
                  "asked again)", self.id, exc)
        self._discard_pending()

    def _drop(self) -> None:
        with self._slot.lock:  # process() counts under the same lock
            self.dropped += 1

    def _discard_pending(self) -> None:
        with self._slot.lock:
            if self._slot.discard():
                self.dropped += 1

    def _api_error(self, exc: VtsApiError) -> None:
        self.api_errors += 1
        self._drop()
        if exc.error_id in (REQUIRES_AUTHENTICATION, TOKEN_DENIED):
            # the session lost its authentication (access revoked in VTube Studio): connect and
            # authenticate again, which requests a new token if the stored one is refused
            log.warning("sink '%s': VTube Studio no longer accepts this session (%s); authenticating again",
                        self.id, exc)
            self.session.close()
            return
        if exc.error_id not in self._seen_errors:
            self._seen_errors.add(exc.error_id)
            log.error("sink '%s': VTube Studio refused the parameters: %s (logged once per error ID)", self.id, exc)
        self.ctx.count_error(exc)

    def close(self):
        thread = getattr(self, "_thread", None)
        if thread is None:
            return
        self._stop.set()
        self._slot.stop()
        thread.join(timeout=self.config.reply_timeout + 1.0)
        self.session.close()
        self._discard_pending()  # a frame the thread could not send (not connected) is a counted drop
        log.info("sink '%s': %d frames sent to VTube Studio, %d dropped, %d reconnects, %d malformed messages "
                 "ignored", self.id, self.sent, self.dropped, self.reconnects, self.session.malformed)
