"""The calibration routine: a neutral, then prompted poses, each a prompt, a countdown and a hold.

It runs on the frames' own clock (a packet's t: the capture time live, the media time from a
file), so a video file replays the same routine. `feed(t, values, meta)` once per frame, values
None on a frame without the face. A hold that saw the face in under a third of its frames, or
(a pose) did not move away from the neutral (adapt.moved_enough), is asked again once
(`retries`), then skipped with the reason; a neutral is never skipped: without one the routine
fails. With a `trigger` (the regressor's neutral capture, see sink.calibration) the neutral
hold starts the capture and keeps only the frames read after it (meta "captures" counts them).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from facegraph.plugins.mappers.adapt import PoseReading, TrainedSolve, moved_enough
from facegraph.plugins.mappers.poses import Pose

NEUTRAL_PROMPT = "Relax your face and look at the camera"
MIN_SHARE = 1 / 3          # of a hold's frames that must show the face
CAPTURE_WAIT = 3.0         # a neutral hold waits this many holds at most for the regressor's capture


@dataclass(frozen=True)
class Step:
    name: str
    prompt: str
    pose: Pose | None      # None: the neutral


class Routine:
    """State machine of one calibration (module docstring); `status()` is what a page or a terminal shows."""

    def __init__(self, poses: list[Pose], solve: TrainedSolve, countdown: float = 2.0, hold: float = 2.0,
                 retries: int = 1, trigger: Callable[[], None] | None = None,
                 say: Callable[[str], None] = lambda text: None, shapes: int = 0):
        self.steps = [Step("neutral", NEUTRAL_PROMPT, None)] + [Step(p.name, p.prompt, p) for p in poses]
        self.solve, self.countdown, self.hold, self.retries = solve, countdown, hold, retries
        self.trigger, self.say, self.shapes = trigger, say, shapes
        self.index, self.attempt, self.phase = 0, 0, "countdown"
        self.started: float | None = None
        self.first: float | None = None
        self.frames: list[np.ndarray] = []
        self.seen = 0
        self.captures_before: int | None = None   # the regressor's capture count when the neutral hold began
        self.captured = False
        self.neutral: np.ndarray | None = None
        self.readings: list[PoseReading] = []
        self.skipped: list[tuple[str, str]] = []
        self.message = ""
        self.elapsed = 0.0
        self.now: float | None = None   # the last frame's t: what "seconds left" counts from

    # --- driving -----------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        return self.phase in ("done", "failed", "cancelled")

    @property
    def step(self) -> Step:
        return self.steps[min(self.index, len(self.steps) - 1)]

    def feed(self, t: float, values: np.ndarray | None, meta: dict | None = None) -> None:
        if self.finished:
            return
        if self.started is None:
            self.first = t
            self._begin(t)
        self.elapsed, self.now = t - self.first, t
        if self.phase == "countdown":
            if t - self.started >= self.countdown:
                self.phase, self.started, self.frames, self.seen = "hold", t, [], 0
                self.captures_before, self.captured = None, False
                if self.step.pose is None and self.trigger is not None:
                    self.captures_before = int((meta or {}).get("captures", 0))
                    self.trigger()
                self.say("  hold ...")
            return
        captured = self.captures_before is None or int((meta or {}).get("captures", 0)) > self.captures_before
        if captured and self.captures_before is not None and not self.captured:
            self.captured, self.started = True, t   # the neutral hold runs from the capture on
        if captured:
            self.seen += 1
            if values is not None:
                self.frames.append(np.asarray(values, np.float32))
        waited = t - self.started
        if (captured and waited >= self.hold) or (not captured and waited >= self.hold * CAPTURE_WAIT):
            self._end_hold(t, captured)

    def cancel(self) -> None:
        if not self.finished:
            self.phase, self.message = "cancelled", "cancelled: nothing saved, the previous calibration is kept"

    # --- steps -------------------------------------------------------------------------
    def _begin(self, t: float) -> None:
        self.phase, self.started = "countdown", t
        step = self.step
        again = " (again)" if self.attempt else ""
        self.say(f"[{self.index + 1}/{len(self.steps)}] {step.prompt}{again} - in {self.countdown:g} s")

    def _end_hold(self, t: float, captured: bool) -> None:
        step = self.step
        if not captured:
            self._again(t, "the regressor did not capture the neutral (no face?)")
            return
        if len(self.frames) < max(3, int(self.seen * MIN_SHARE)):
            self._again(t, f"the face was seen in {len(self.frames)} of {self.seen} frames")
            return
        frames = np.stack(self.frames)
        if step.pose is None:
            self.neutral = frames
        else:
            reading = PoseReading(step.name, step.pose.indices, frames)
            if not moved_enough(self.solve, self.neutral, reading):
                self._again(t, "the face did not move away from the neutral")
                return
            self.readings.append(reading)
        self.say("  ok")
        self._next(t)

    def _again(self, t: float, reason: str) -> None:
        if self.attempt < self.retries:
            self.attempt += 1
            self.message = f"{self.step.name}: {reason}; once more"
            self.say(f"  {self.message}")
            self._begin(t)
            return
        if self.step.pose is None:
            self.phase, self.message = "failed", f"neutral: {reason}; the routine needs a neutral (nothing saved)"
            self.say(f"  {self.message}")
            return
        self.skipped.append((self.step.name, reason))
        self.message = f"{self.step.name}: {reason}; skipped"
        self.say(f"  {self.message}")
        self._next(t)

    def _next(self, t: float) -> None:
        self.index += 1
        self.attempt = 0
        if self.index >= len(self.steps):
            if not self.readings:
                self.phase, self.message = "failed", "no pose was held: nothing saved"
            else:
                self.phase = "done"
            return
        self._begin(t)

    # --- what to show ------------------------------------------------------------------
    def status(self) -> dict:
        """Step, prompt, phase and seconds left, progress, the last message, and the rig making the pose."""
        step, now = self.step, self.now
        left = None
        if not self.finished and self.started is not None and now is not None:
            length = self.countdown if self.phase == "countdown" else self.hold
            left = round(max(0.0, length - (now - self.started)), 1)
        pose = step.pose.weights(self.shapes) if step.pose is not None and self.shapes else [0.0] * self.shapes
        return {"step": self.index + 1, "steps": len(self.steps), "name": step.name, "prompt": step.prompt,
                "phase": self.phase, "left": left, "attempt": self.attempt, "message": self.message,
                "held": [r.name for r in self.readings], "skipped": [name for name, _ in self.skipped],
                "pose": pose, "elapsed": round(self.elapsed, 1)}
