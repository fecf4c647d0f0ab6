"""animate.peak: the paper's animation of a still image, neutral -> peak -> neutral, at `fps`.

Frames: with N = round((attack + hold + release) * fps), A = round(attack * fps) and
H = round((attack + hold) * fps) - A, frame n (0-based) of a cycle is

    n < A          ease(n / A) * peak        rise: frame 0 is neutral (all zeros)
    A <= n < A+H   peak                      frame A equals the input exactly
    n >= A+H       ease(1 - k / R') * peak   release, k = n - A - H, R = N - A - H

where R' = R - 1 without `loop` (the take ends on a neutral frame) and R with `loop` (the
next cycle's frame 0 is the neutral one). Frame A is always the peak: with no hold frame
and a single release frame, that frame is the peak and the take ends on it. An
Expression's pose stays as in the image.

Clock: output packets carry the animation's own clock, `seq` = frame number since the
first frame and `t` = t0 + seq / fps. Offline (or `realtime: false`) the frames of a peak
are emitted at once from process() with t0 = the peak packet's `t`. In real time (live
mode, or `realtime: true`) a player thread emits each frame at its time (t0 = monotonic
time at the start), each frame a `ctx.after` timer that the runtime runs on the node's own
thread; a newer peak replaces a pending one (with `loop`, at the next cycle). The image
source ends after one frame: the runtime keeps the node open for its pending frame timer,
so the take plays to its end (without `loop`) or until the graph is stopped (with `loop`).
"""

from __future__ import annotations

import numpy as np

from facegraph.engine import ConfigError, Field, Input, Node, NodeError, Output, Schema
from facegraph.engine.ports import SameAs
from facegraph.plugins.filters.channels import WEIGHTS_OR_EXPRESSION, Sanitizer, has_face, sanitize
from facegraph.values.easing import EASINGS, ease, scale_value


def frame_counts(attack: float, hold: float, release: float, fps: float) -> tuple[int, int, int]:
    """(A, H, R): frames of rise, hold and release; A + H + R = round(duration * fps)."""
    a = round(attack * fps)
    ah = round((attack + hold) * fps)
    n = round((attack + hold + release) * fps)
    return a, ah - a, n - ah


def curve(attack: float, hold: float, release: float, fps: float, easing: str, loop: bool) -> np.ndarray:
    """The amount of peak (0..1) at every frame of one cycle."""
    a, h, r = frame_counts(attack, hold, release, fps)
    rise = [ease(n / a, easing) for n in range(a)]
    span = r if loop else r - 1
    if span > 0:
        fall = [ease(1.0 - k / span, easing) for k in range(r)]
    else:  # one release frame: it must be the peak frame when there is no hold
        fall = [1.0 if loop or h == 0 else 0.0] * r
    return np.array(rise + [1.0] * h + fall, np.float64)


class PeakNode(Node):
    """Animates one still expression: neutral -> peak over `attack` s, `hold`, back over `release`.

    Output is a stream at `fps` of the input's type (Weights or Expression) with its own
    clock (seq = frame number, t = start + seq / fps); `easing` linear (as in the paper) or
    smoothstep; `loop` repeats until the graph stops (needs real time: live mode or
    `realtime: true`). Frame 0 is neutral, frame round(attack * fps) equals the peak.
    """

    type_name = "animate.peak"
    inputs = {"in": Input(WEIGHTS_OR_EXPRESSION, "the peak: an image's Weights or Expression")}
    outputs = {"out": Output(SameAs("in"), "the animation's frames, of the input's type")}
    config_schema = Schema(
        fps=Field(float, 30.0, "frames per second of the animation", min=0.1, max=1000),
        attack=Field(float, 0.5, "seconds from neutral to the peak", min=0),
        hold=Field(float, 0.5, "seconds at the peak", min=0),
        release=Field(float, 0.5, "seconds from the peak back to neutral", min=0),
        easing=Field(str, "linear", "curve of rise and release", choices=EASINGS),
        loop=Field(bool, False, "repeat until the graph stops (live graphs)"),
        realtime=Field((bool, str), "auto", "emit each frame at its time: true, false, or auto (= live mode)",
                       choices=[True, False, "auto"]),
    )

    @classmethod
    def check_config(cls, config) -> None:
        a, h, r = frame_counts(config.attack, config.hold, config.release, config.fps)
        if h + r < 1:
            raise ConfigError("release", f"hold + release must last at least one frame at {config.fps:g} fps "
                                         f"(the peak frame); found hold {config.hold:g} s, release "
                                         f"{config.release:g} s")

    def open(self, ctx) -> None:
        c = self.config
        self.realtime = ctx.mode == "live" if c.realtime == "auto" else c.realtime
        if c.loop and not self.realtime:
            raise NodeError("config 'loop': a looping animation needs real time: run in live mode or set "
                            "realtime: true (offline it would never end)")
        self.sanitizer = Sanitizer()
        self.amounts = curve(c.attack, c.hold, c.release, c.fps, c.easing, c.loop)
        self.frame = 0             # the animation clock: frames emitted so far
        self.t0: float | None = None
        self.peak = None           # the peak being played (real time)
        self.next_peak = None      # the newest peak waiting for the next take
        self.index = 0             # frame of the current cycle
        self.timer = None          # the next frame's ctx.after timer; None when idle
        self.now = ctx.timers.clock

    def process(self, packets):
        packet = packets["in"]
        peak = sanitize(self.sanitizer, packet, self.ctx.count_error)
        if not has_face(peak):
            raise ValueError("the peak has no face: nothing to animate")
        if self.realtime:
            self.next_peak = peak
            if self.timer is None:
                self._start_take()
            return None
        if self.t0 is None:
            self.t0 = packet.t
        for amount in self.amounts:
            self.emit("out", scale_value(peak, float(amount), ease_pose_too=False), self.frame,
                      self.t0 + self.frame / self.config.fps)
            self.frame += 1
        return None

    # --- real time: one ctx.after timer per frame, on the node's thread -------------------
    def _start_take(self) -> None:
        fps = self.config.fps
        now = self.now()
        if self.t0 is None or self.t0 + self.frame / fps < now - 1.0 / fps:
            self.t0 = now - self.frame / fps  # idle since the last take: restart the clock now
        self._next_cycle()

    def _next_cycle(self) -> None:
        """Play the waiting peak, or the same one again when looping; go idle otherwise."""
        if self.next_peak is not None:
            self.peak, self.next_peak = self.next_peak, None
        elif not self.config.loop:
            self.timer = None
            return
        self.index = 0
        self._schedule()

    def _schedule(self) -> None:
        due = self.t0 + self.frame / self.config.fps
        self.timer = self.ctx.after(max(0.0, due - self.now()), self._play_frame)

    def _play_frame(self) -> None:
        due = self.t0 + self.frame / self.config.fps
        self.emit("out", scale_value(self.peak, float(self.amounts[self.index]), ease_pose_too=False),
                  self.frame, due)
        self.frame += 1
        self.index += 1
        if self.index < len(self.amounts):
            self._schedule()
        else:
            self._next_cycle()
