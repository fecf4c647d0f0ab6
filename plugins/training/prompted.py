"""Simulated performers going through the calibration routine: the renders of their prompted poses.

Each performer holds a neutral, then every prompted pose (mappers/poses.py) imperfectly, as the
issue's measure asks: the pose's shapes at one intensity U(0.6, 1.0), two of its neighbouring
shapes (those whose vertex motion overlaps the pose's most) leaking in at U(0, 0.2) each, and the
head turned a little (yaw, pitch U(-5, 5) degrees per pose, +-0.5 between a hold's frames). Every
render is read against the performer's own neutral, head frontal, as a live capture is
(dataset.py), so a benchmark scores calibrated against uncalibrated on identical readings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from facegraph.plugins.mappers.adapt import PoseReading
from facegraph.plugins.mappers.poses import Pose
from facegraph.plugins.rigs.view import View

FRAMES = 3          # renders per hold (a live hold gives ~60; these differ by the head's jitter)
LEAKS = 2           # neighbouring shapes leaking into each pose
TURN = 5.0          # degrees: the per-pose head turn's range
STREAM = 0xCA1      # this simulation's random stream


def neighbours(deltas: np.ndarray, members: tuple[int, ...], count: int = 3) -> list[int]:
    """The `count` shapes, outside `members`, whose per-vertex motion overlaps the pose's most."""
    motion = np.linalg.norm(deltas, axis=2)                     # (shapes, vertices)
    pose = motion[list(members)].sum(axis=0)
    overlap = motion @ pose / (np.linalg.norm(motion, axis=1) * np.linalg.norm(pose) + 1e-12)
    overlap[list(members)] = -np.inf
    return [int(i) for i in np.argsort(-overlap)[:count]]


@dataclass(frozen=True)
class Routine:
    """The rows rendered for `performers` people: per person a neutral hold then one hold per pose."""

    weights: np.ndarray          # (performers * group, shapes)
    views: list
    poses: tuple[Pose, ...]
    intensity: np.ndarray        # (performers, poses): how fully each pose was held

    @property
    def group(self) -> int:
        return FRAMES * (1 + len(self.poses))

    def readings(self, features: np.ndarray, found: np.ndarray, person: int) -> tuple[np.ndarray, list[PoseReading]]:
        """Person `person`'s neutral frames and pose readings (frames without a face left out)."""
        start = person * self.group
        rows = [slice(start + FRAMES * h, start + FRAMES * (h + 1)) for h in range(1 + len(self.poses))]
        kept = [features[r][found[r]] for r in rows]
        return kept[0], [PoseReading(p.name, p.indices, k) for p, k in zip(self.poses, kept[1:]) if len(k)]


def simulate(deltas: np.ndarray, poses: list[Pose], performers: int, seed: int = 0) -> Routine:
    """Draw every performer's imperfect holds (see the module docstring)."""
    rng = np.random.default_rng([STREAM, seed])
    shapes = len(deltas)
    near = {p.name: neighbours(deltas, p.indices) for p in poses}
    weights, views, intensity = [], [], np.zeros((performers, len(poses)))
    for person in range(performers):
        holds = [np.zeros(shapes)]
        for j, pose in enumerate(poses):
            w = np.zeros(shapes)
            intensity[person, j] = a = rng.uniform(0.6, 1.0)
            w[list(pose.indices)] = a
            for k in rng.choice(near[pose.name], size=min(LEAKS, len(near[pose.name])), replace=False):
                w[k] = rng.uniform(0.0, 0.2)
            holds.append(w)
        for h, w in enumerate(holds):
            yaw, pitch = rng.uniform(-TURN, TURN, 2) if h else (0.0, 0.0)
            for _ in range(FRAMES):
                weights.append(w)
                views.append(View(yaw=float(yaw + rng.uniform(-0.5, 0.5)), pitch=float(pitch + rng.uniform(-0.5, 0.5))))
    return Routine(np.asarray(weights, np.float32), views, tuple(poses), intensity)
