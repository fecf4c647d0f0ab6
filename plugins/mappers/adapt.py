"""Adapting a trained blendshape solve to one performer, from a neutral and a few prompted poses.

The solve (plugins/training/blend_solve.py) reads stage-1 coefficients x through one matrix,
``u = x A + beta + pull`` (A = S^-1 D^T / L): u is what the trained forward model ``x = x0 + w D``
expects to be ``w K`` (K = D S^-1 D^T / L, the exported ``I - step``), with noise of covariance
proportional to K. So a person's own forward model can be told in u's 1-per-shape space alone:
``u = u_n + w G``, u_n their neutral's reading and G's row k what shape k moves on their face.
The trained model is u_n = 0, G = K; the calibrated solve minimises the same weighted
least squares with G and u_n (objective ``(u - u_n - w G) K^+ (...)^T / 2`` plus the trained
sparsity pull), which is again a solve of the exported form: new constants, nothing else.

The fit, from the prompted readings:
- u_n: the neutral hold's median reading, shrunk toward 0 by how far it is beyond its own
  frame-to-frame noise;
- a pose prompting shapes S was held at an unknown intensity a in [0.6, 1] (people do not hit
  100 %): a is read from the pose's reading along the trained direction, clipped to that range,
  so a weaker or stronger reading beyond the range is the person's direction, not their effort;
- what other shapes held at 0..LEAK explain of the rest is leakage (nobody moves one muscle
  alone): without this step the fit made performers worse (ict52 0.0915 -> 0.0928 active MAE);
- the part left is the person's; it is shrunk toward the trained direction (James-Stein: by
  its size against the frames' noise and an allowance, POSE_SLACK of the pose, for effort and
  head turn), and shared between the pose's shapes by least norm. Shapes no pose prompted
  keep K's rows.
Norms are taken in the solve's own metric (K^+), so every direction counts as the solve weighs it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

INTENSITY = (0.6, 1.0)   # how fully a prompted pose is held: the range the routine's prompts ask for
# Set on facs50's varied people, checked on ict52's FaceKit identities (docs/calibration.md):
LEAK = 0.25              # the most another shape may leak into a pose (people do not isolate one muscle)
POSE_SLACK = 0.3         # what of a pose's reading effort and head turn may explain (relative size)
SOLVE_KEYS = ("solve_to_rhs", "solve_rhs_bias", "solve_warm", "solve_step")


@dataclass(frozen=True)
class TrainedSolve:
    """The exported solve's constants (ONNX initializers) that calibration reads and replaces."""

    to_rhs: np.ndarray      # A (inputs, shapes)
    rhs_bias: np.ndarray    # beta (shapes,)
    step: np.ndarray        # I - K
    pull: float             # the sparsity pull lam / L (metadata 'solve_pull'; estimated in older files)

    @classmethod
    def from_initializers(cls, inits: dict, pull: float | None = None) -> "TrainedSolve":
        missing = [k for k in SOLVE_KEYS if k not in inits]
        if missing:
            raise ValueError("the mapper has no blendshape solve (trained with --mapper mlp?): "
                             "calibration adapts the solve of a solve or solve+mlp mapper")
        beta = np.asarray(inits["solve_rhs_bias"], np.float64)
        if pull is None:
            # beta = -x0 A - pull, and x0 (the training renders' mean offset at w = 0) is near 0 with
            # offsets read against each face's own neutral: the pull is about -beta's median
            pull = max(0.0, float(-np.median(beta)))
        return cls(np.asarray(inits["solve_to_rhs"], np.float64), beta,
                   np.asarray(inits["solve_step"], np.float64), float(pull))

    @property
    def K(self) -> np.ndarray:
        return np.eye(len(self.step)) - self.step

    @property
    def shapes(self) -> int:
        return len(self.step)

    def reading(self, x: np.ndarray) -> np.ndarray:
        """u for rows of stage-1 coefficients: the trained model's w K, plus noise."""
        return np.asarray(x, np.float64) @ self.to_rhs + self.rhs_bias + self.pull


@dataclass(frozen=True)
class PoseReading:
    """A prompted pose: the shapes it asks for (indices into the rig's) and the frames read while held."""

    name: str
    shapes: tuple[int, ...]
    frames: np.ndarray   # (n, inputs) stage-1 coefficients


@dataclass
class Adaptation:
    """A performer's forward model in u-space: neutral u_n and the rows of G that differ from K."""

    neutral: np.ndarray                      # (shapes,)
    directions: dict[int, np.ndarray]        # shape index -> its row of G
    report: list[dict] = field(default_factory=list)

    def forward(self, K: np.ndarray) -> np.ndarray:
        G = K.copy()
        for k, row in self.directions.items():
            G[k] = row
        return G


def _metric(K: np.ndarray) -> np.ndarray:
    return np.linalg.pinv(K, hermitian=True)


def _size2(v: np.ndarray, metric: np.ndarray) -> float:
    return float(v @ metric @ v)


def _held(solve: TrainedSolve, frames: np.ndarray, metric: np.ndarray) -> tuple[np.ndarray, float]:
    """A hold's reading (median frame) and the squared noise of that estimate (frames' spread / n)."""
    u = solve.reading(frames)
    centre = np.median(u, axis=0)
    if len(u) < 2:
        return centre, 0.0
    spread = u - u.mean(axis=0)
    return centre, float(np.einsum("ij,jk,ik->", spread, metric, spread)) / (len(u) - 1) / len(u)


def moved_enough(solve: TrainedSolve, neutral: np.ndarray, pose: PoseReading, fraction: float = 0.3) -> bool:
    """Whether a hold is away from the neutral by at least `fraction` of the trained pose at 80 %."""
    K = solve.K
    metric = _metric(K)
    d = np.median(solve.reading(pose.frames), axis=0) - np.median(solve.reading(neutral), axis=0)
    expected = 0.8 * K[list(pose.shapes)].sum(axis=0)
    return _size2(d, metric) >= fraction ** 2 * _size2(expected, metric)


def _leakage(K: np.ndarray, residual: np.ndarray, S: list[int], most: float, steps: int = 200) -> np.ndarray:
    """The part of a pose's residual that other shapes held at 0..`most` explain (box-constrained least squares
    in the solve's metric: with K K^+ = I, |r - l K|^2 = const - 2 l.r + l K l), as a reading."""
    others = np.setdiff1d(np.arange(len(K)), S)
    H, b = K[np.ix_(others, others)], residual[others]
    step = 1.0 / max(float(np.linalg.eigvalsh(H).max()), 1e-12)
    leaked = np.zeros(len(others))
    for _ in range(steps):
        leaked = np.clip(leaked - step * (leaked @ H - b), 0.0, most)
    return leaked @ K[others]


def fit_performer(solve: TrainedSolve, neutral: np.ndarray, poses: Sequence[PoseReading],
                  slack: float = POSE_SLACK, intensity: tuple[float, float] = INTENSITY,
                  leak: float = LEAK) -> Adaptation:
    """The performer's adaptation from the neutral hold's frames and the prompted poses' (module docstring)."""
    K = solve.K
    metric = _metric(K)
    u_n, noise_n = _held(solve, np.asarray(neutral), metric)
    size = _size2(u_n, metric)
    keep_n = max(0.0, 1.0 - noise_n / size) if size > 0 else 0.0
    u_n = keep_n * u_n
    report = [{"pose": "neutral", "kept": round(keep_n, 3)}]
    rows, labels, residuals = [], [], []
    for pose in poses:
        S = list(pose.shapes)
        u_p, noise = _held(solve, pose.frames, metric)
        d = u_p - u_n
        trained = K[S].sum(axis=0)                          # the pose at 100 % on the trained face
        along = float(d @ metric @ trained) / max(_size2(trained, metric), 1e-12)
        a = float(np.clip(along, *intensity))
        residual = d - a * trained
        if leak:
            residual = residual - _leakage(K, residual, S, leak)
        r2 = _size2(residual, metric)
        allowance = noise + (slack * a) ** 2 * _size2(trained, metric)
        keep = max(0.0, 1.0 - allowance / r2) if r2 > 0 else 0.0
        label = np.zeros(len(K))
        label[S] = a
        labels.append(label)
        residuals.append(keep * residual)
        rows.extend(S)
        report.append({"pose": pose.name, "intensity": round(along, 3), "held_as": round(a, 3), "kept": round(keep, 3)})
    directions: dict[int, np.ndarray] = {}
    if labels:
        prompted = sorted(set(rows))
        L = np.stack(labels)[:, prompted]                  # (poses, prompted shapes)
        R = np.stack(residuals)                            # (poses, shapes)
        # least-norm share of each pose's residual among its shapes (a shape in two poses: both count)
        delta = np.linalg.lstsq(L, R, rcond=None)[0]
        for j, k in enumerate(prompted):
            directions[k] = K[k] + delta[j]
    return Adaptation(u_n, directions, report)


def calibrated_constants(solve: TrainedSolve, adaptation: Adaptation) -> dict[str, np.ndarray]:
    """New values of the solve's initializers (SOLVE_KEYS) for this performer, float32."""
    K = solve.K
    metric = _metric(K)
    G = adaptation.forward(K)
    M = metric @ G.T                           # u -> the data term's gradient constant, in G's frame
    hessian = G @ metric @ G.T
    hessian = (hessian + hessian.T) / 2
    scale = max(float(np.linalg.eigvalsh(hessian).max()), 1e-12)
    offset = solve.rhs_bias + solve.pull - adaptation.neutral
    return {"solve_to_rhs": (solve.to_rhs @ M / scale).astype(np.float32),
            "solve_rhs_bias": ((offset @ M - solve.pull) / scale).astype(np.float32),
            "solve_warm": np.linalg.pinv(hessian / scale, hermitian=True).astype(np.float32),
            "solve_step": (np.eye(len(K)) - hessian / scale).astype(np.float32)}
