"""A still's own neutral face, estimated from the one image: identity and expression fitted apart.

    model = StillNeutral.load()                         # the shipped model (data/still_neutral.npz)
    neutral = model.estimate(generic_offsets)           # (1434,) the person's neutral, as offsets from the generic

A photo with no neutral was read against MediaPipe's canonical face, so its offsets held the
person's face shape as well as the expression: a long jaw read as a dropped jaw. As a 3D morphable
model separates identity from expression, this model writes what a still's offsets from the generic
face show as

    g = mu_identity + identity + mu_expression + expression,

identity ~ N(0, U L U^T) (the face shapes of many people, rank R) and expression ~ N(0, S) (the
expressions of many samples, full rank), and takes the posterior mean of mu_identity + identity
given g (Woodbury: one (R x 1434) and one (1434 x R) product per still):

    neutral = mu_identity + U (L^-1 + U^T S^-1 U)^-1 U^T S^-1 (g - mu_identity - mu_expression).

The two distributions are learned by `build_still_neutral` from renders of the sample rigs on
varied people (rigs/people.py): each person's neutral read against the generic face, and random
expressions read against their person's own neutral (see its script,
plugins/training/still_neutral_fit.py). A captured, image or estimated neutral always wins; this
replaces only the generic face.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

DEFAULT_PATH = Path(__file__).with_name("data") / "still_neutral.npz"
RANK = 60               # identity directions kept
NOISE = 1e-3            # of the mean expression variance, added to every direction (the stable points have ~none)


@dataclass(frozen=True)
class StillNeutral:
    """The fitted model as its constants: neutral = mean + basis @ (gain @ (g - centre))."""

    mean: np.ndarray     # (D,) mean identity offset (the face mesh's reading of people against the generic face)
    centre: np.ndarray   # (D,) mean identity + mean expression
    basis: np.ndarray    # (D, R)
    gain: np.ndarray     # (R, D)

    def estimate(self, generic_offsets: np.ndarray) -> np.ndarray:
        g = np.asarray(generic_offsets, np.float64).reshape(-1)
        return self.mean + self.basis @ (self.gain @ (g - self.centre))

    def save(self, path: str | Path) -> None:
        np.savez_compressed(path, mean=self.mean.astype(np.float32), centre=self.centre.astype(np.float32),
                            basis=self.basis.astype(np.float32), gain=self.gain.astype(np.float32))

    @classmethod
    def load(cls, path: str | Path = DEFAULT_PATH) -> "StillNeutral":
        with np.load(path, allow_pickle=False) as raw:
            parts = {k: raw[k].astype(np.float64) for k in ("mean", "centre", "basis", "gain")}
        d = parts["mean"].shape[0]
        if parts["basis"].shape[0] != d or parts["gain"].shape[1] != d or parts["centre"].shape != (d,):
            raise ValueError(f"{path}: inconsistent shapes in the still-neutral model")
        return cls(**parts)


def build_still_neutral(identities: np.ndarray, expressions: np.ndarray, rank: int = RANK,
                        noise: float = NOISE) -> StillNeutral:
    """Fit the model from people's neutral offsets against the generic face (n, D) and expression offsets
    against each person's own neutral (m, D)."""
    identities = np.asarray(identities, np.float64)
    expressions = np.asarray(expressions, np.float64)
    mean_id, mean_ex = identities.mean(0), expressions.mean(0)
    centred = identities - mean_id
    # identity directions from the people's spread (an SVD of n x D: n is a few hundred)
    _, spread, vt = np.linalg.svd(centred, full_matrices=False)
    rank = min(rank, int((spread > 1e-6 * spread[0]).sum()))
    basis = vt[:rank].T                                   # (D, R)
    variance = spread[:rank] ** 2 / len(identities)
    ex = expressions - mean_ex
    covariance = ex.T @ ex / len(ex)
    covariance += noise * np.trace(covariance) / len(covariance) * np.eye(len(covariance))
    s_inv_u = np.linalg.solve(covariance, basis)          # S^-1 U, (D, R)
    inner = np.diag(1.0 / variance) + basis.T @ s_inv_u   # L^-1 + U^T S^-1 U
    gain = np.linalg.solve(inner, s_inv_u.T)              # (R, D)
    return StillNeutral(mean_id, mean_id + mean_ex, basis, gain)
