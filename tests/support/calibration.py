"""A small solve mapper fitted on a known linear face, and people whose faces move otherwise, for the calibration tests."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from facegraph.plugins.training.blend_solve import BlendSolve
from facegraph.plugins.training.export import save_mapper

SHAPES = ("jawOpen", "mouthSmileLeft", "mouthSmileRight", "eyeBlinkLeft", "eyeBlinkRight", "browInnerUp",
          "cheekPuff", "mouthPucker")
INPUTS = tuple(f"x{i}" for i in range(40))
REGRESSOR = "test.calibration"
NOISE = 0.02


@dataclass
class Face:
    """x = x0 + w D + noise: the trained face, or a person whose shape directions differ."""

    x0: np.ndarray
    D: np.ndarray

    def read(self, w: np.ndarray, rng) -> np.ndarray:
        w = np.atleast_2d(w)
        return (self.x0 + w @ self.D + rng.normal(0, NOISE, (len(w), self.D.shape[1]))).astype(np.float32)


def trained_face(seed: int = 0) -> Face:
    rng = np.random.default_rng(seed)
    return Face(np.zeros(len(INPUTS)), rng.normal(0, 1, (len(SHAPES), len(INPUTS))))


def person(face: Face, changed: dict[int, float], seed: int = 1, turn: float = 0.3) -> Face:
    """The trained face with shape k's direction `changed[k]` times as large, turned by `turn` of its size, and
    a neutral offset."""
    rng = np.random.default_rng(seed)
    D = face.D.copy()
    for k, scale in changed.items():
        D[k] = scale * D[k] + turn * np.linalg.norm(D[k]) * rng.normal(0, 1, len(INPUTS)) / np.sqrt(len(INPUTS))
    return Face(face.x0 + rng.normal(0, 0.05, len(INPUTS)), D)


def sparse_weights(count: int, rng, active: int = 2) -> np.ndarray:
    w = np.zeros((count, len(SHAPES)))
    for row in w:
        row[rng.choice(len(SHAPES), active, replace=False)] = rng.uniform(0.2, 1.0, active)
    return w


def write_mapper(path: Path, face: Face, seed: int = 0) -> BlendSolve:
    """Fit the solve on 3,000 readings of `face` and write it as `rig train` writes a solve mapper."""
    rng = np.random.default_rng(seed)
    w = sparse_weights(3000, rng)
    solve = BlendSolve.fit(face.read(w, rng), w)
    save_mapper(None, path, INPUTS, SHAPES, {"regressor": REGRESSOR, "rig": "test", "mapper": "solve",
                                             "solve_pull": repr(float(solve.pull))}, solve)
    return solve


def holds(face: Face, poses, rng, frames: int = 5, intensity=(0.6, 1.0)):
    """The routine's readings of `face`: neutral frames and one PoseReading per pose, held imperfectly."""
    from facegraph.plugins.mappers.adapt import PoseReading

    neutral = face.read(np.zeros((frames, len(SHAPES))), rng)
    readings = []
    for pose in poses:
        w = np.zeros(len(SHAPES))
        w[list(pose.indices)] = rng.uniform(*intensity)
        readings.append(PoseReading(pose.name, pose.indices, face.read(np.tile(w, (frames, 1)), rng)))
    return neutral, readings


def names_json(path: Path) -> dict:
    import onnx

    return {p.key: json.loads(p.value) if p.key.endswith("_names") else p.value
            for p in onnx.load(str(path)).metadata_props}


def poses(mapper_path, names=("jaw open", "smile", "eyes closed")):
    """The routine's poses for the test mapper (its shapes read as ARKit names), by name."""
    from facegraph.plugins.mappers.calibration_sink import choose, rig_shapes
    from facegraph.plugins.mappers.poses import poses_for

    return choose(poses_for(rig_shapes(mapper_path, "", SHAPES)), list(names))
