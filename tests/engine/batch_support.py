"""Clips and graphs for the `facegraph batch` tests: short videos of the sample portrait moving."""

from __future__ import annotations

from pathlib import Path

from tests.plugins.face_support import REPO, model_ready, on_canvas, portrait, write_clip

GRAPH = REPO / "graphs" / "video_to_csv.yaml"
# Live Link Face timecodes from zero, not the wall clock: two runs of one clip give the same bytes
DETERMINISTIC = ["--set", "take.timecode=zero"]


def make_clips(folder: Path, count: int, frames: int, size=(320, 240)) -> list[Path]:
    """`count` MJPG clips of `frames` frames; clip k drifts by its own offset so no two are alike."""
    model_ready()
    image = portrait()
    folder.mkdir(parents=True, exist_ok=True)
    clips = []
    for k in range(count):
        sway = [abs(i % 24 - 12) for i in range(frames)]   # back and forth, so a long clip stays on the canvas
        shots = [on_canvas(image, size, (-100 + 3 * s + 2 * k, -140 + 2 * s)) for s in sway]
        clips.append(write_clip(folder / f"take{k}.avi", shots))
    return clips


def outputs(folder: Path) -> dict[str, bytes]:
    """Every file directly in `folder` but the report, by name."""
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file() and p.name != "batch-report.json"}
