"""source.image: still images from a file, a folder or a glob, as frames."""

from __future__ import annotations

import glob
import logging
import os
import re

import cv2
import numpy as np

from facegraph.engine import ConfigError, Field, NodeError, Output, Schema, Source
from facegraph.engine.ports import FRAME
from facegraph.plugins.sources.image_size import MAX_PIXELS, check_declared_size

log = logging.getLogger("facegraph")

# What OpenCV's imread can decode (a folder is filtered by these; a glob or a file is taken as given).
IMAGE_EXTENSIONS = frozenset(
    ".bmp .dib .jpeg .jpg .jpe .jp2 .png .webp .avif .pbm .pgm .ppm .pxm .pnm .pfm .sr .ras "
    ".tiff .tif .exr .hdr .pic".split())


def _natural_key(path: str) -> list:
    """Sort key that puts frame2.png before frame10.png."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", path)]


def resolve_images(pattern: str) -> list[str]:
    """The files `pattern` names, in natural sorted order: one file, a folder's images, or a glob."""
    if glob.has_magic(pattern):
        files = [p for p in glob.glob(pattern, recursive=True) if os.path.isfile(p)]
    elif os.path.isdir(pattern):
        files = [os.path.join(pattern, name) for name in os.listdir(pattern)
                 if os.path.splitext(name)[1].lower() in IMAGE_EXTENSIONS
                 and os.path.isfile(os.path.join(pattern, name))]
    elif os.path.isfile(pattern):
        files = [pattern]
    else:
        files = []
    return sorted(files, key=_natural_key)


def read_image(path: str, max_pixels: int = MAX_PIXELS) -> np.ndarray | None:
    """HxWx3 uint8 BGR, or None when the file cannot be read or decoded.

    ValueError when its header declares more than `max_pixels` (checked before decoding).
    """
    try:
        data = np.fromfile(path, np.uint8)  # imdecode: works for any path encoding
    except OSError:
        return None
    if data.size == 0:
        return None
    check_declared_size(data, max_pixels, path)   # the whole file: a JPEG's frame header may lie past 64 KB of APP1
    image = cv2.imdecode(data, cv2.IMREAD_COLOR)
    if image is None:
        return None
    image.setflags(write=False)
    return image


class ImageSource(Source):
    """Still images as frames (HxWx3 uint8, BGR order): one file, a folder or a glob, sorted.

    Files are read in natural sorted order (frame2 before frame10); a folder contributes the files
    with an image extension. The whole list is emitted `repeat` times (0 = forever: a still image
    for a live graph). A file that cannot be decoded is skipped with a counted error naming it.
    `seq` counts emitted frames; `t` is the time each was emitted. The graph runs downstream
    nodes in image mode (MediaPipe's IMAGE running mode): each image is read as if alone.
    """

    type_name = "source.image"
    running_mode = "image"   # unrelated stills: nothing downstream tracks or smooths across them
    outputs = {"frame": Output(FRAME, "HxWx3 uint8, BGR (OpenCV order)")}
    config_schema = Schema(
        path=Field(str, doc="an image file, a folder of images, or a glob such as shots/*.png", file="read"),
        fps=Field(float, 0.0, "frames per second; 0 = as fast as downstream accepts", min=0),
        repeat=Field(int, 1, "times to emit the whole list; 0 = forever", min=0),
        max_pixels=Field(int, MAX_PIXELS, "an image whose header declares more pixels is skipped and counted, "
                                          "before decoding (decompression bombs)", min=1),
    )

    @classmethod
    def check_config(cls, config) -> None:
        if not config.path:
            raise ConfigError("path", "expected an image file, folder or glob, found ''")
        if not resolve_images(config.path):
            what = "folder has no image files" if os.path.isdir(config.path) else "matches no files"
            raise ConfigError("path", f"{config.path!r} {what}")

    def open(self, ctx):
        super().open(ctx)
        self.files = resolve_images(self.config.path)
        if not self.files:  # the files went away between validation and start
            raise NodeError(f"config 'path': {self.config.path!r} matches no files")
        self._cache: dict[str, np.ndarray] = {}
        self._too_large: set[str] = set()

    def total(self) -> int | None:
        return len(self.files) * self.config.repeat if self.config.repeat else None

    def _image(self, path: str) -> np.ndarray | None:
        if path in self._cache:
            return self._cache[path]
        try:
            image = read_image(path, self.config.max_pixels)
        except ValueError as exc:   # a decompression bomb: counted, skipped, nothing decoded
            self._too_large.add(path)
            self.ctx.count_error(exc, None)
            return None
        if image is not None and len(self.files) == 1:
            self._cache[path] = image  # a still repeated forever is decoded once
        return image

    def produce(self):
        cfg = self.config
        pace = self.ctx.pacer(cfg.fps)
        seq = 0
        rounds = 0
        while cfg.repeat == 0 or rounds < cfg.repeat:
            emitted_this_round = 0
            for path in self.files:
                image = self._image(path)
                if image is None:
                    if path not in self._too_large:
                        self.ctx.count_error(ValueError(f"cannot decode image {path}"), seq)
                    continue
                if not pace.wait(seq):
                    return
                yield self.packet(image, seq, pace.due(seq), captured=True)   # the frame clock's time
                seq += 1
                emitted_this_round += 1
            if emitted_this_round == 0:
                raise NodeError(f"config 'path': none of the {len(self.files)} files of "
                                f"{cfg.path!r} could be decoded as an image")
            rounds += 1
            if self.ctx.stop_requested():
                return
