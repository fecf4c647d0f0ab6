"""Media for the I/O node tests: test videos whose frames say their index (run graphs with facegraph.engine.testing)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


def level_frame(i: int, size=(64, 48)) -> np.ndarray:
    """A uniform frame whose grey level identifies frame i (levels 0, 6, 12, ...)."""
    return np.full((size[1], size[0], 3), (i * 6) % 256, np.uint8)


def write_video(path: Path, frames: int, fps: float = 25.0, size=(64, 48), fourcc: str = "MJPG") -> Path:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, size)
    assert writer.isOpened(), "OpenCV cannot write test videos"
    for i in range(frames):
        writer.write(level_frame(i, size))
    writer.release()
    return path


def frame_level(frame: np.ndarray) -> int:
    """Which level_frame index a decoded (lossy) frame shows."""
    return int(round(float(frame.mean()) / 6))
