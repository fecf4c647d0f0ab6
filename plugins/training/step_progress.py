"""The progress line of training steps: engine/progress.py's Progress (shared with `facegraph run`)."""

from facegraph.engine.progress import Progress

__all__ = ["Progress"]
