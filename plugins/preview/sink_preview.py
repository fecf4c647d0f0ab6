"""sink.preview: serves a live page of the graph: the frame with its landmarks, the weights as bars,
head pose, fps and latency, and the rig animated in 3D in the browser (three.js, WebGL).

`process` only leaves the newest input set in a one-slot mailbox; a publisher thread turns it
into messages (JSON, and a small JPEG at `jpeg_fps`) at most `rate` times a second and offers
them to each viewer's bounded queue (server.py), so the graph never waits for a browser, and
with no tab open nothing is encoded at all.
"""

from __future__ import annotations

import json
import logging
import math
import os
import threading
import time

import cv2
import numpy as np

from facegraph.engine import ConfigError, Field, Input, NodeError, Schema, Sink
from facegraph.engine.ports import FRAME
from facegraph.values.ports import EXPRESSION, LANDMARKS, WEIGHTS
from facegraph.plugins.calibration import store as store
from facegraph.plugins.net.latest_slot import LatestSlot
from facegraph.plugins.rigs.rig import RigError, load_rig

from facegraph.plugins.preview import controls
from facegraph.plugins.preview.guard import is_loopback
from facegraph.plugins.preview.rig_asset import load_rig_asset

log = logging.getLogger("facegraph")


def _finite(values) -> list:
    """Floats rounded for the page; NaN/inf become null (JSON has no NaN)."""
    return [round(v, 4) if math.isfinite(v) else None for v in values]


def _pose(pose) -> dict | None:
    if pose is None:
        return None
    angles = {"yaw": float(pose.yaw), "pitch": float(pose.pitch), "roll": float(pose.roll)}
    return {k: round(v, 2) for k, v in angles.items()} if all(map(math.isfinite, angles.values())) else None


class PreviewSink(Sink):
    """A live web page of the graph on http://127.0.0.1:PORT (frame, landmarks, weights, pose, 3D rig).

    Wire any of `frame`, `landmarks`, `expression`, `weights`; the URL is logged at start
    (`port: 0` picks a free port). The page shows the frame (a JPEG of at most `jpeg_width`
    pixels, `jpeg_fps` a second) with the landmarks drawn over it, one bar per weight (or per
    coefficient of the expression when no weights are wired), head pose, the input fps and
    the capture-to-send latency, and the `rig` animated by the weights in WebGL. With
    `neutral_port` it has a "capture neutral" button (OSC to that trigger); with `mapper_port`
    a menu of the `mappers` files, loaded through the mapper's control port. Each tab has a
    queue of `queue` messages (the oldest dropped, counted); the server accepts only its own
    Host and Origin, and binds another address than loopback only with `remote: true`.
    """

    type_name = "sink.preview"
    inputs = {
        "frame": Input(FRAME, "the camera/video frame", optional=True),
        "landmarks": Input(LANDMARKS, "face landmarks, drawn over the frame", optional=True),
        "expression": Input(EXPRESSION, "stage-1 coefficients (bars when no weights are wired) and pose",
                            optional=True),
        "weights": Input(WEIGHTS, "rig weights: the bars and the 3D rig", optional=True),
    }
    config_schema = Schema(
        host=Field(str, "127.0.0.1", "address to serve on (another than loopback needs remote: true)"),
        port=Field(int, 0, "TCP port; 0 = a free one (the URL is logged)", min=0, max=65535),
        remote=Field(bool, False, "allow a non-loopback host: anyone who reaches it sees the camera"),
        rig=Field(str, "", "rig file (rig.yaml) shown in 3D; '' = no 3D view", file="read"),
        jpeg_width=Field(int, 320, "width of the frame sent to the page (never enlarged)", min=16, max=4096),
        jpeg_fps=Field(float, 10.0, "frames sent to the page per second (0 = no frame)", min=0),
        jpeg_quality=Field(int, 70, "JPEG quality", min=10, max=100),
        rate=Field(float, 30.0, "weight updates sent per second", min=1),
        queue=Field(int, 8, "messages queued per viewer before the oldest is dropped", min=1, max=1024),
        neutral_port=Field(int, None, "OSC port of a neutral trigger (regressor.geometry or filter.calibrate "
                                      "osc_port); none = no button", min=1, max=65535),
        neutral_host=Field(str, "127.0.0.1", "host of that trigger"),
        neutral_address=Field(str, "/facegraph/neutral", "its OSC address (/facegraph/calibrate for "
                                                         "filter.calibrate)"),
        mapper_node=Field(str, "", "id of the mapper node whose control port swaps mappers"),
        mapper_port=Field(int, 0, "that node's control_port (0 = no mapper menu)", min=0, max=65535),
        mapper_host=Field(str, "127.0.0.1", "host of that control port"),
        mappers=Field(list, [], "mapper files the page offers", items=str),
        mapper_rigs=Field(list, [], "the rig file of each of `mappers`, in the same order ('' = none): loading "
                                    "that mapper shows its rig in 3D", items=str),
        mapper_timeout=Field(float, 10.0, "seconds to wait for the mapper's answer", min=0.1),
        calibration_name=Field(str, "", "the page's calibration routine saves under this name ('' = no routine)",
                               check=lambda v: store.check_name(v) if v else None),
        calibration_model=Field(str, "", "the mapper file the routine calibrates (mapper.mlp `model`)", file="read"),
        calibration_dir=Field(str, "", "calibrations folder; default: calibrations/ under the user's data dir"),
        calibration_neutral=Field(bool, False, "neutral_port is the regressor's capture: the routine's neutral "
                                               "also captures it"),
        calibration_countdown=Field(float, 2.0, "the routine's seconds to get ready for each pose", min=0.0),
        calibration_hold=Field(float, 2.0, "the routine's seconds to hold each pose", min=0.2),
        calibration_poses=Field(list, [], "the routine's poses by name (default: all the rig has)", items=str),
        hold=Field(bool, False, "when the inputs end, keep serving the page with the last frame until the graph "
                                "is stopped (Ctrl-C)"),
    )

    @classmethod
    def check_config(cls, config) -> None:
        if not config.host or any(c in config.host for c in "/?#@ []"):
            raise ConfigError("host", f"expected a host name or address, found {config.host!r}")
        if not is_loopback(config.host) and not config.remote:
            raise ConfigError("host", f"{config.host} is not a loopback address; set remote: true to serve "
                                      "other machines (whoever reaches it sees the camera)")
        if config.mapper_port and not config.mapper_node:
            raise ConfigError("mapper_node", "mapper_port needs the id of the mapper node")
        if config.mappers and not config.mapper_port:
            raise ConfigError("mappers", "a mapper menu needs mapper_port (the mapper's control_port)")
        if not config.neutral_address.startswith("/"):
            raise ConfigError("neutral_address", f"expected an OSC address starting with '/', found "
                                                 f"{config.neutral_address!r}")
        if config.rig:
            try:
                load_rig(config.rig)
            except RigError as exc:
                raise ConfigError("rig", str(exc)) from None
        if config.calibration_name and not config.calibration_model:
            raise ConfigError("calibration_model", "the calibration routine needs the mapper file it calibrates")
        if config.calibration_model:   # read now (bounded): a bad file is a start-up line, not a failed button
            from facegraph.plugins.mappers.calibration import read_model
            from facegraph.plugins.mappers.mapper_files import MapperFileError

            try:
                read_model(config.calibration_model)
            except MapperFileError as exc:
                raise ConfigError("calibration_model", str(exc)) from None
        if len(config.mapper_rigs) > len(config.mappers):
            raise ConfigError("mapper_rigs", f"{len(config.mapper_rigs)} rig files for {len(config.mappers)} mappers")
        for path in config.mapper_rigs:
            try:
                if path:
                    load_rig(path)
            except RigError as exc:
                raise ConfigError("mapper_rigs", str(exc)) from None

    def open(self, ctx):
        super().open(ctx)
        from facegraph.plugins.preview.server import PreviewServer   # websockets only when a preview runs

        cfg = self.config
        try:
            rig = load_rig_asset(cfg.rig) if cfg.rig else None
        except RigError as exc:
            raise NodeError(f"config 'rig': {exc}") from None
        self._shown = rig
        self._mapper_rigs = self._load_mapper_rigs(rig)
        self._slot = LatestSlot()   # newer packets replace one the publisher has not taken, silently
        self._last = None           # the newest packets: what `hold` keeps showing after the inputs end
        self.held = False
        self._loading = threading.Lock()
        self._session = None   # the calibration routine in progress (or last run), fed on the graph thread
        self.arrivals = 0
        self.fps = 0.0
        try:
            self.server = PreviewServer(cfg.host, cfg.port, rig, self._hello, self._command, cfg.queue,
                                        tuple({id(a): a for a in self._mapper_rigs if a is not None}.values()))
        except OSError as exc:
            raise NodeError(f"config 'port': cannot listen on {cfg.host}:{cfg.port}: {exc.strerror or exc}") from None
        self.url = self.server.url
        if cfg.remote and not is_loopback(cfg.host):
            log.warning("sink '%s': the preview is served on %s (remote: true): anyone who can reach this "
                        "machine on port %d sees the camera and can trigger a neutral capture",
                        self.id, cfg.host, self.server.port)
        log.info("sink '%s': preview at %s", self.id, self.url)
        self._thread = threading.Thread(target=self._publish, name=f"fg-preview-{self.id}", daemon=True)
        self._thread.start()

    # --- graph thread -------------------------------------------------------------------------
    def process(self, packets):
        session = self._session
        if session is not None and session.outcome is None and "expression" in packets:
            if session.feed(packets["expression"]) and session.outcome[0] == "saved":
                # the mapper applies it (its control port answers in up to mapper_timeout: not on this thread)
                threading.Thread(target=self._apply_calibration, name=f"fg-preview-{self.id}-calibrate",
                                 daemon=True).start()
        with self._slot.lock:
            self._slot.put(packets)
            self.arrivals += 1
        self._last = packets

    def _hold(self) -> None:
        """The inputs ended: serve the last packets again every half second (a tab opened now sees the
        last frame) until the graph is stopped."""
        self.held = True
        last = self._last
        log.info("sink '%s': the graph ended; the page stays up at %s with its last frame until Ctrl-C",
                 self.id, self.server.url)
        while True:
            if last is not None:
                with self._slot.lock:
                    self._slot.put(last)
            if not self.ctx.sleep(0.5):   # False once the graph is stopping (Ctrl-C)
                return

    # --- publisher thread ---------------------------------------------------------------------
    def _publish(self) -> None:
        interval, jpeg_interval = 1.0 / self.config.rate, 1.0 / self.config.jpeg_fps if self.config.jpeg_fps else 0
        next_state = next_jpeg = 0.0
        fps_start, fps_count = time.monotonic(), 0
        while True:
            packets = self._slot.take(next_state)
            if packets is None:
                return
            now = time.monotonic()
            next_state = now + interval
            if now - fps_start >= 1.0:
                with self._slot.lock:
                    arrivals = self.arrivals
                self.fps, fps_start, fps_count = (arrivals - fps_count) / (now - fps_start), now, arrivals
            if not self.server.has_viewers():
                continue   # nobody watching: encode nothing
            try:
                self.server.broadcast(lambda: [json.dumps(self._state(packets, now))])
                if jpeg_interval and now >= next_jpeg and ("frame" in packets or "landmarks" in packets):
                    next_jpeg = now + jpeg_interval
                    self.server.broadcast(lambda: self._frame(packets))
            except Exception as exc:   # a value the page cannot show: counted, never fatal
                self.ctx.count_error(exc)

    def _state(self, packets: dict, now: float) -> dict:
        ref = next(iter(packets.values()))
        state = {"type": "state", "seq": ref.seq, "fps": round(self.fps, 1),
                 # a NaN or infinite time would make the page's JSON.parse reject the whole message
                 "latency_ms": round((now - ref.t) * 1000, 1) if ref.captured and math.isfinite(ref.t) else None,
                 "names": [], "values": [], "face": False, "pose": None}
        weights, expression = packets.get("weights"), packets.get("expression")
        if weights is not None:
            w = weights.value
            state.update(names=list(w.names), values=_finite(w.values.tolist()), face=bool(w.face), pose=_pose(w.pose))
        elif expression is not None and expression.value.faces:
            face = expression.value.faces[0]
            state.update(names=list(face.names), values=_finite(face.values.tolist()), face=True, pose=_pose(face.pose))
        if state["pose"] is None and expression is not None and expression.value.faces:
            state["pose"] = _pose(expression.value.faces[0].pose)
        session = self._session
        state["calibration"] = session.status() if session is not None else None
        return state

    def _frame(self, packets: dict) -> list:
        """The frame header (seq, size, landmarks scaled to the JPEG) and the JPEG bytes, if a frame is wired."""
        frame, landmarks = packets.get("frame"), packets.get("landmarks")
        ref = frame or landmarks
        if frame is not None:
            image = np.asarray(frame.value)
            height, width = image.shape[:2]
        else:
            width, height = landmarks.value.image_size
        scale = min(1.0, self.config.jpeg_width / max(1, width))
        out_w, out_h = max(1, round(width * scale)), max(1, round(height * scale))
        faces = []
        if landmarks is not None:
            for face in landmarks.value.faces:
                xy = np.round(face.points[:, :2] * scale, 1).reshape(-1)
                faces.append([v if math.isfinite(v) else None for v in xy.tolist()])
        header = {"type": "frame", "seq": ref.seq, "width": out_w, "height": out_h, "landmarks": faces,
                  "jpeg": frame is not None}
        if frame is None:
            return [json.dumps(header)]
        if image.ndim == 3 and image.shape[2] == 4:
            image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
        if scale < 1.0:
            image = cv2.resize(image, (out_w, out_h), interpolation=cv2.INTER_AREA)
        ok, jpeg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, self.config.jpeg_quality])
        if not ok:
            raise ValueError(f"frame of shape {image.shape} could not be encoded as JPEG")
        return [json.dumps(header), jpeg.tobytes()]

    def _load_mapper_rigs(self, configured):
        """One RigAsset (or None) per mapper; a rig file given twice, or the configured one, is loaded once."""
        assets, by_path = [], {}
        if configured is not None and self.config.rig:
            by_path[os.path.realpath(self.config.rig)] = configured
        for k, path in enumerate(self.config.mapper_rigs):
            if path and os.path.realpath(path) not in by_path:
                try:
                    by_path[os.path.realpath(path)] = load_rig_asset(path, prefix=f"m{k}/")
                except RigError as exc:
                    raise NodeError(f"config 'mapper_rigs': {exc}") from None
            assets.append(by_path[os.path.realpath(path)] if path else None)
        return assets

    # --- the page's commands (server threads) -------------------------------------------------
    def _hello(self) -> dict:
        cfg = self.config
        rig = self._shown.describe() if self._shown is not None else None
        return {"type": "hello", "node": self.id, "rig": rig, "neutral": cfg.neutral_port is not None,
                "calibration": cfg.calibration_name,
                "mappers": list(cfg.mappers), "mapper_node": cfg.mapper_node,
                "inputs": sorted(self.ctx.connected)}

    def _command(self, viewer, command: dict) -> dict | None:
        """Runs a page's command; ValueError for a malformed one (ignored and counted by the server)."""
        cfg = self.config
        kind = command["type"]
        if kind == "neutral":
            if cfg.neutral_port is None:
                return {"type": "reply", "command": kind, "ok": False, "text": "no neutral trigger in this graph"}
            text = controls.send_neutral(cfg.neutral_host, cfg.neutral_port, cfg.neutral_address)
            log.info("sink '%s': %s from the page", self.id, text)
            return {"type": "reply", "command": kind, "ok": True, "text": text}
        if kind == "mapper":
            index = command.get("index")
            if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(cfg.mappers):
                raise ValueError(f"mapper index {index!r}")
            if not self._loading.acquire(blocking=False):
                return {"type": "reply", "command": kind, "ok": False, "text": "another mapper is loading"}
            try:
                ok, text = controls.load_mapper(cfg.mapper_host, cfg.mapper_port, cfg.mapper_node,
                                                cfg.mappers[index], cfg.mapper_timeout)
            finally:
                self._loading.release()
            log.log(logging.INFO if ok else logging.WARNING, "sink '%s': mapper from the page: %s", self.id, text)
            out = {"type": "reply", "command": kind, "ok": ok, "text": text, "index": index}
            shows = self._mapper_rigs[index] if index < len(self._mapper_rigs) else None
            if ok and shows is not None:   # the new mapper drives its own rig: the tabs switch to it
                self._shown = shows
                out["rig"] = shows.describe()
                # other tabs as well (best effort: a stalled tab may drop it, and gets it with its next hello)
                message = json.dumps({"type": "rig", "rig": out["rig"]})
                self.server.broadcast(lambda: [message])
            return out
        if kind == "calibrate":
            return self._calibrate(command.get("action"))
        raise ValueError(f"unknown command {kind!r}")

    def _calibrate(self, action) -> dict:
        """Start or cancel the calibration routine (plugins/mappers/routine.py) on the expression input."""
        from facegraph.plugins.mappers.calibration_sink import CalibrationSession
        from facegraph.plugins.mappers.mapper_files import MapperFileError

        cfg = self.config
        if action not in ("start", "cancel"):
            raise ValueError(f"calibrate action {action!r}")
        if not cfg.calibration_name or "expression" not in self.ctx.connected:
            return {"type": "reply", "command": "calibrate", "ok": False,
                    "text": "no calibration routine here (facegraph preview GRAPH --calibration NAME)"}
        session = self._session
        if action == "cancel":
            if session is None or session.outcome is not None:
                return {"type": "reply", "command": "calibrate", "ok": False, "text": "no routine is running"}
            session.cancel()
            return {"type": "reply", "command": "calibrate", "ok": True, "text": session.outcome[1]}
        if session is not None and session.outcome is None:
            return {"type": "reply", "command": "calibrate", "ok": False, "text": "the routine is already running"}
        trigger = None
        if cfg.calibration_neutral and cfg.neutral_port is not None:
            def trigger():
                controls.send_neutral(cfg.neutral_host, cfg.neutral_port, cfg.neutral_address)
        try:
            self._session = CalibrationSession(cfg.calibration_name, cfg.calibration_model, folder=cfg.calibration_dir,
                                               poses=cfg.calibration_poses, countdown=cfg.calibration_countdown,
                                               hold=cfg.calibration_hold,
                                               trigger=trigger, say=lambda text: log.info("sink '%s': %s", self.id,
                                                                                          text.strip()))
        except (MapperFileError, ConfigError) as exc:
            return {"type": "reply", "command": "calibrate", "ok": False, "text": str(exc)}
        return {"type": "reply", "command": "calibrate", "ok": True,
                "text": f"calibration '{cfg.calibration_name}' started: follow the prompts"}

    def _apply_calibration(self) -> None:
        """Have the running mapper load the calibration just saved; the page hears how it went."""
        cfg = self.config
        if not cfg.mapper_port:
            text, ok = f"saved: run with --set {cfg.mapper_node or 'MAPPER'}.calibration={cfg.calibration_name}", True
        else:
            ok, text = controls.calibrate_mapper(cfg.mapper_host, cfg.mapper_port, cfg.mapper_node,
                                                 cfg.calibration_name, cfg.mapper_timeout)
        log.log(logging.INFO if ok else logging.WARNING, "sink '%s': calibration: %s", self.id, text)
        message = json.dumps({"type": "reply", "command": "calibrate", "ok": ok, "text": text})
        self.server.broadcast(lambda: [message])

    def close(self):
        thread = getattr(self, "_thread", None)
        if thread is None:
            return
        if self.config.hold and not self.ctx.stop_requested():
            self._hold()
        self._slot.stop()
        thread.join(timeout=2.0)
        server = self.server
        server.close()
        log.info("sink '%s': preview served %d connections; %d messages dropped for slow viewers, %d malformed "
                 "messages ignored, %d requests refused (Host/Origin)", self.id, server.connections,
                 server.dropped_total(), server.malformed, server.refused)
