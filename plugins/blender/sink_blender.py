"""sink.blender: a take's weights as shape-key keyframes (and the head as rotation keys) in a .blend file.

Frames are gathered while the graph runs; at the end one Blender run (runtime.py,
keyframes_worker.py) opens the template (the user's character, never modified) or a new scene,
keys each weight onto the object's shape key of the same name (or the one `keys` maps it to) at
frame 1 + n for the n-th frame of an offline take, 1 + round((t - t0) * fps) live (t: the
capture time, so dropped frames leave gaps), keys the head pose as quaternions on the `head` object, sets the scene's frame rate and
range, and saves to `path`. Weights without a shape key are named in the summary line.
"""

from __future__ import annotations

import json
import logging
import os
import tempfile
from pathlib import Path

import numpy as np

from facegraph.engine import ConfigError, Field, Input, NodeError, Schema, Sink
from facegraph.engine.files import check_output
from facegraph.plugins.blender.runtime import find_blender, run_script
from facegraph.values.ports import WEIGHTS
from facegraph.values.pose import quaternion_xyzw

log = logging.getLogger("facegraph")

WORKER = Path(__file__).with_name("keyframes_worker.py")
# facegraph's camera axes (x to the image's right, y up, z toward the viewer) in Blender's
# (x right, y away from the front view, z up): a face looking at the camera looks down -Y.
TO_BLENDER = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def head_quaternion(pose) -> np.ndarray:
    """(w, x, y, z) of the head's rotation in Blender's axes (the pose's rotation conjugated into them):
    turning toward the subject's left is + about Blender's Z."""
    x, y, z, w = quaternion_xyzw(TO_BLENDER @ np.asarray(pose.rotation, np.float64) @ TO_BLENDER.T)
    return np.array([w, x, y, z])


class BlenderSink(Sink):
    """Weights -> shape-key keyframes on a Blender object, saved as a .blend (docs/blender.md)."""

    type_name = "sink.blender"
    inputs = {"weights": Input(WEIGHTS, "the weights to key (names matched to shape keys)")}
    config_schema = Schema(
        path=Field(str, doc="the .blend file to write (its folder is created)", file="write"),
        template=Field(str, "", "your .blend to key into (copied, never changed); '' = a new scene with a "
                                "placeholder mesh that has one shape key per weight", file="read"),
        object=Field(str, "Face", "the object whose shape keys are keyed"),
        keys=Field(dict, {}, "weight name -> shape key name; other names are keyed as they are"),
        head=Field(str, "", "an object to key the head rotation on (quaternion); '' = none"),
        fps=Field(float, 30.0, "the scene's frame rate (live: frame = 1 + round(seconds * fps))", min=1, max=1000),
        overwrite=Field(bool, False, "replace an existing file"),
    )

    @classmethod
    def check_config(cls, config) -> None:
        if not config.path.lower().endswith(".blend"):
            raise ConfigError("path", f"expected a .blend file, found {config.path!r}")
        if config.template and not config.template.lower().endswith(".blend"):
            raise ConfigError("template", f"expected a .blend file, found {config.template!r}")
        bad = [k for k, v in config.keys.items() if not isinstance(v, str) or not v]
        if bad:
            raise ConfigError(f"keys.{bad[0]}", f"expected a shape key name, found {config.keys[bad[0]]!r}")
        if not config.object:
            raise ConfigError("object", "expected an object name")

    def open(self, ctx):
        super().open(ctx)
        path = self.config.path
        check_output(path, self.config.overwrite, "a .blend file")
        if self.config.template and not os.path.isfile(self.config.template):
            raise NodeError(f"config 'template': no such file {self.config.template}")
        self.blender = find_blender()   # no Blender: one line now, not after a whole take
        self.names: tuple[str, ...] | None = None
        self.rows: dict[int, np.ndarray] = {}
        self.heads: dict[int, np.ndarray] = {}
        self.t0: float | None = None
        self.seq0 = 0
        self.live = ctx.mode == "live"

    def process(self, packets):
        packet = packets["weights"]
        weights = packet.value
        if self.names is None:
            self.names, self.t0, self.seq0 = weights.names, packet.t, packet.seq
        elif weights.names != self.names:
            raise ValueError(f"the weights' names changed mid-take ({len(weights.names)} names, "
                             f"{len(self.names)} at the start)")
        if not np.all(np.isfinite(weights.values)):
            raise ValueError("a weight is NaN or infinite; the frame is not keyed")
        frame = 1 + (int(round((packet.t - self.t0) * self.config.fps)) if self.live else packet.seq - self.seq0)
        self.rows[frame] = np.asarray(weights.values, np.float32)
        if weights.pose is not None and np.all(np.isfinite(weights.pose.rotation)):
            self.heads[frame] = head_quaternion(weights.pose)

    def close(self):
        if getattr(self, "names", None) is None:
            return
        frames = np.array(sorted(self.rows), np.int64)
        path = Path(self.config.path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix="facegraph-take-") as tmp:
            take = Path(tmp) / "take.npz"
            arrays = {"names": np.array(json.dumps(list(self.names))), "frames": frames,
                      "weights": np.stack([self.rows[f] for f in frames])}
            if self.config.head and all(f in self.heads for f in frames):
                arrays["head"] = np.stack([self.heads[f] for f in frames]).astype(np.float32)
            np.savez(take, **arrays)
            job = {"take": str(take), "out": str(path.resolve()), "template": self.config.template and
                   str(Path(self.config.template).resolve()), "object": self.config.object,
                   "keys": dict(self.config.keys), "head": self.config.head, "rate": float(self.config.fps)}
            result = run_script(WORKER, job)
        missing = f"; no shape key for {', '.join(result['missing'])}" if result["missing"] else ""
        log.info("sink '%s': keyed %d frames x %d shape keys on '%s' into %s (Blender %s)%s", self.id,
                 result["frames"], len(result["keyed"]), self.config.object, path, result["blender"], missing)
