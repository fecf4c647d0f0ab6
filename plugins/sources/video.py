"""source.video: frames of a video file through OpenCV, stamped with the file's own timestamps."""

from __future__ import annotations

import logging
import os
import stat
import time

import cv2

from facegraph.engine import ConfigError, Field, NodeError, Output, Schema, Source
from facegraph.engine.ports import FRAME

log = logging.getLogger("facegraph")


def open_video(path: str) -> cv2.VideoCapture:
    """Open `path` with OpenCV or raise NodeError naming the file and the reason."""
    if not os.path.exists(path):
        raise NodeError(f"config 'path': no such video file: {path}")
    if os.path.isdir(path):
        raise NodeError(f"config 'path': expected a video file, found a folder: {path}")
    if not stat.S_ISREG(os.stat(path).st_mode):   # OpenCV blocks forever on a FIFO
        raise NodeError(f"config 'path': expected a video file, found a device, FIFO or socket: {path}")
    if not os.access(path, os.R_OK):
        raise NodeError(f"config 'path': video file is not readable (permissions): {path}")
    cap = cv2.VideoCapture(path)
    if not cap.isOpened():
        cap.release()
        raise NodeError(f"config 'path': OpenCV cannot open {path} as a video "
                        "(not a video, or a codec OpenCV's FFmpeg does not have)")
    return cap


class VideoSource(Source):
    """Frames of a video file (HxWx3 uint8, BGR order); `t` from the file's timestamps.

    `seq` is the frame index in the file (it keeps counting across loops). `t` of the first
    frame is the monotonic time it was read; later frames add their presentation time in the
    file, so `t` differences are media time (with `realtime: false` they run ahead of the wall
    clock, so end-to-end latency is measured only with `realtime: true`). A stream that breaks
    part-way stops cleanly and logs how many frames were read. Frames are read-only arrays.
    """

    type_name = "source.video"
    outputs = {"frame": Output(FRAME, "HxWx3 uint8, BGR (OpenCV order)")}
    config_schema = Schema(
        path=Field(str, doc="video file (any format OpenCV's FFmpeg reads)", file="read"),
        realtime=Field(bool, False, "pace at the file's frame rate; false = as fast as downstream accepts"),
        loop=Field(bool, False, "start again at `start` after the end"),
        start=Field(float, 0.0, "first second to read", min=0),
        end=Field(float, 0.0, "stop at this second (exclusive); 0 = the end of the file", min=0),
    )

    @classmethod
    def check_config(cls, config) -> None:
        if not config.path:
            raise ConfigError("path", "expected a video file path, found ''")
        if config.end and config.end <= config.start:
            raise ConfigError("end", f"expected a time after start ({config.start} s), found {config.end}")

    def open(self, ctx):
        super().open(ctx)
        self.cap = open_video(self.config.path)
        fps = self.cap.get(cv2.CAP_PROP_FPS)
        self.fps = fps if fps and fps == fps and 1 <= fps <= 1000 else 30.0  # missing/garbage rate
        self.expected = int(self.cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        self._first = self._read_first()
        if self._first is None:
            self.cap.release()
            raise NodeError(f"config 'path': no frame of {self.config.path} could be decoded"
                            + (f" at or after {self.config.start} s" if self.config.start else ""))

    def total(self) -> int | None:
        """Frames from `start` to `end` by the container's frame count (an estimate); None when looping."""
        if self.config.loop or self.expected <= 0:
            return None
        last = min(self.expected, round(self.config.end * self.fps)) if self.config.end else self.expected
        return max(1, last - round(self.config.start * self.fps))

    def _read(self) -> tuple[int, float, object] | None:
        """The next (index, seconds, frame), or None at the end or a broken stream."""
        ok, frame = self.cap.read()
        if not ok or frame is None:
            return None
        index = int(self.cap.get(cv2.CAP_PROP_POS_FRAMES)) - 1
        seconds = self.cap.get(cv2.CAP_PROP_POS_MSEC) / 1000.0
        if index < 0:
            index = self._last_index + 1
        # Containers without usable timestamps report 0 for every frame: fall back to index/fps.
        if index > 0 and seconds <= 0:
            seconds = index / self.fps
        self._last_index = index
        return index, seconds, frame

    def _read_first(self):
        """Seek to `start` and return the first frame at or after it."""
        self._last_index = -1
        start = self.config.start
        if start:
            self.cap.set(cv2.CAP_PROP_POS_MSEC, start * 1000.0)
        half_frame = 0.5 / self.fps
        while True:
            item = self._read()
            if item is None or item[1] >= start - half_frame:
                return item

    def produce(self):
        cfg = self.config
        anchor = None          # monotonic time of the first frame
        offset = 0.0           # media time added by earlier loops
        seq = None
        emitted = 0
        item = self._first
        self._first = None
        while True:
            first_seconds = item[1] if item is not None else 0.0
            last_seconds = first_seconds
            in_pass = 0
            while item is not None:
                index, seconds, frame = item
                if cfg.end and seconds >= cfg.end:
                    break
                media = offset + seconds - first_seconds
                if anchor is None:
                    anchor = time.monotonic()
                t = anchor + media
                if cfg.realtime and not self.ctx.sleep_until(t):
                    return
                seq = index if seq is None or index > seq else seq + 1
                frame.setflags(write=False)  # shared by every consumer of the packet
                yield self.packet(frame, seq, t, captured=cfg.realtime)  # paced: t is when it is "captured"
                emitted += 1
                in_pass += 1
                last_seconds = seconds
                item = self._read()
            # The container's frame count is an estimate: only a clear shortfall is a broken stream.
            if item is None and not cfg.end and self.expected and self._last_index + 2 < self.expected:
                log.warning("node '%s': %s: stream broke at frame %d of %d (truncated or corrupt); "
                            "read %d frames", self.id, cfg.path, self._last_index + 1, self.expected, in_pass)
            if not cfg.loop or in_pass == 0 or self.ctx.stop_requested():
                break
            offset += last_seconds - first_seconds + 1.0 / self.fps
            self.cap.release()
            self.cap = open_video(cfg.path)
            item = self._read_first()
        log.info("node '%s': read %d frames from %s", self.id, emitted, cfg.path)
        self.frames_read = emitted

    def close(self):
        cap = getattr(self, "cap", None)
        if cap is not None:
            cap.release()
