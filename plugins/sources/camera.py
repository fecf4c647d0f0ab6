"""source.camera: capture through OpenCV's camera backend for the OS, reporting the granted mode and surviving unplugging."""

from __future__ import annotations

import logging
import os
import time

import cv2

from facegraph.engine import ConfigError, Field, NodeError, Output, Schema, Source
from facegraph.engine.ports import FRAME

from facegraph.plugins.sources.camera_backends import BACKENDS, BackendError, Plan, devices_line, list_devices, plan

__all__ = ["CameraSource", "list_devices"]   # list_devices: importers of the Linux-only era

log = logging.getLogger("facegraph")


def fourcc_text(code: float) -> str:
    code = int(code)
    text = "".join(chr((code >> 8 * i) & 0xFF) for i in range(4))
    return text if code and text.isprintable() else "?"


class CameraSource(Source):
    """Frames from a camera (HxWx3 uint8, BGR order), via OpenCV's camera backend for the OS.

    `device` is an index or a path. With `backend: auto` an index opens through V4L2 on Linux
    (and must exist as /dev/videoN), DirectShow on Windows, AVFoundation on macOS
    (camera_backends.plan). The requested mode is applied as FOURCC, size, fps, and the mode
    the device actually granted (from the first frame and the driver) is logged. A missing
    device stops start-up with one line (listing the devices on Linux). A device that disappears mid-run is retried with backoff (logged once) and
    the stream resumes when it returns; `seq` keeps counting, `t` is the capture time.
    A path or URL with `auto` or `any` lets OpenCV pick (e.g. a stream URL, or a video file).
    """

    type_name = "source.camera"
    outputs = {"frame": Output(FRAME, "HxWx3 uint8, BGR (OpenCV order)")}
    config_schema = Schema(
        device=Field((int, str), 0, "index (0 = the first camera; /dev/video0 on Linux) or device path"),
        width=Field(int, 640, "requested width; 0 = the device's default", min=0),
        height=Field(int, 480, "requested height; 0 = the device's default", min=0),
        fps=Field(float, 30.0, "requested frame rate; 0 = the device's default", min=0),
        fourcc=Field(str, "", "requested pixel format, e.g. MJPG or YUYV; '' = the device's default"),
        backend=Field(str, "auto", "OpenCV capture backend: auto (the OS's), v4l2, dshow, msmf, avfoundation, "
                      "or any (OpenCV chooses)", choices=tuple(BACKENDS)),
        retry_max=Field(float, 5.0, "longest wait between reopen attempts after losing the device, s",
                        min=0.05),
    )

    @classmethod
    def check_config(cls, config) -> None:
        if config.fourcc and (len(config.fourcc) != 4 or not config.fourcc.isascii()):
            raise ConfigError("fourcc", f"expected 4 ASCII characters such as MJPG, found {config.fourcc!r}")
        if isinstance(config.device, int) and config.device < 0:
            raise ConfigError("device", f"expected an index >= 0 or a path, found {config.device}")

    @property
    def target(self) -> str:
        return self.plan.label

    def _capture(self) -> cv2.VideoCapture | None:
        """Open and configure the device; None when it cannot be opened."""
        cfg = self.config
        cap = cv2.VideoCapture(self.plan.target, self.plan.api)
        if not cap.isOpened():
            cap.release()
            return None
        # Order matters on V4L2: the format decides which sizes and rates exist.
        if cfg.fourcc:
            cap.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter_fourcc(*cfg.fourcc))
        if cfg.width and cfg.height:
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, cfg.width)
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, cfg.height)
        if cfg.fps:
            cap.set(cv2.CAP_PROP_FPS, cfg.fps)
        cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)  # a live source wants the newest frame, not a backlog
        return cap

    def _present(self) -> bool:
        """False when the plan names a path that is not there (a camera unplugged on Linux)."""
        return self.plan.must_exist is None or os.path.exists(self.plan.must_exist)

    def open(self, ctx):
        super().open(ctx)
        cfg = self.config
        try:
            self.plan: Plan = plan(cfg.device, cfg.backend)
        except BackendError as exc:
            raise NodeError(f"config 'backend': {exc}") from None
        if not self._present():
            what = "no camera" if isinstance(cfg.device, int) or self.plan.backend == "v4l2" else "no such file"
            raise NodeError(f"config 'device': {what} {self.target}; {devices_line()}")
        self.cap = self._capture()
        if self.cap is None:
            raise NodeError(f"config 'device': cannot open {self.target} with backend {self.plan.backend} "
                            f"(no camera there, busy, no permission, or not a capture device); {devices_line()}")
        ok, frame = self.cap.read()
        if not ok or frame is None:
            self.cap.release()
            raise NodeError(f"config 'device': {self.target} opened but delivered no frame")
        self._pending = frame
        self.granted = (frame.shape[1], frame.shape[0], self.cap.get(cv2.CAP_PROP_FPS),
                        fourcc_text(self.cap.get(cv2.CAP_PROP_FOURCC)))
        asked = f"{cfg.width}x{cfg.height} @ {cfg.fps:g} fps {cfg.fourcc or 'default'}"
        log.info("node '%s': %s granted %dx%d @ %g fps %s (requested %s)", self.id, self.target,
                 *self.granted, asked)

    def _recover(self) -> bool:
        """After a failed read: reopen with backoff until a frame arrives (True) or stopping (False)."""
        lost_at = time.monotonic()
        log.warning("node '%s': camera %s stopped delivering frames; retrying with backoff", self.id, self.target)
        self.cap.release()
        delay, attempts = 0.1, 0
        while self.ctx.sleep(delay):
            attempts += 1
            cap = self._capture() if self._present() else None
            ok, frame = cap.read() if cap is not None else (False, None)
            if ok and frame is not None:
                self.cap, self._pending = cap, frame
                log.warning("node '%s': camera %s is back after %.1f s", self.id, self.target,
                            time.monotonic() - lost_at)
                return True
            if cap is not None:
                cap.release()
            log.debug("node '%s': reopen attempt %d of %s failed", self.id, attempts, self.target)
            delay = min(self.config.retry_max, delay * 2)
        return False

    def produce(self):
        seq = 0
        while not self.ctx.stop_requested():
            if self._pending is not None:
                frame, self._pending = self._pending, None
            else:
                ok, frame = self.cap.read()
                if not ok or frame is None:
                    if not self._recover():
                        return
                    continue
            t = time.monotonic()
            frame.setflags(write=False)
            yield self.packet(frame, seq, t, captured=True)
            seq += 1

    def close(self):
        cap = getattr(self, "cap", None)
        if cap is not None:
            cap.release()
