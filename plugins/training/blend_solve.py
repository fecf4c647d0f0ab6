"""Stage 2's first layer: a blendshape solve on a linear model of what stage 1 reads.

A rig's shapes add up linearly; what the face tracker reads of a render does so only roughly,
and with noise that is far from uniform: some landmark directions barely move with any shape
but jitter with light and pose, others carry a whole shape. Fitting an MLP to 1,434 offsets
learns that noise along with the signal (20,000 renders: held-out active error 3x the
training error). This layer instead

1. fits the forward model ``x = x0 + w D`` (offsets from weights) by least squares on the
   training renders, and the covariance S of what it leaves over (tracker noise, camera
   conditions);
2. for a new x solves ``min (x - x0 - w D) S^-1 (...)^T / 2 + lam * sum(w)`` over
   ``0 <= w <= 1`` (generalised least squares with the rig's weight range and a sparsity
   pull), by accelerated projected gradient (FISTA) started from the clipped unconstrained
   solution, for a fixed number of steps.

Fixed steps make it a plain feed-forward function: it exports to ONNX as matrix products and
clips, so the mapper file stays self-contained. The MLP that follows (trainer.py) is trained on
the solve's output and corrects what the linear model cannot say (e.g. a lip roll that the
tracker reads only once the mouth is open).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from onnx import helper, numpy_helper

# Noise directions whose variance is below this fraction of the largest are floored to it: the
# 37 alignment points have (almost) no residual at all, and an exact inverse would divide by ~0.
NOISE_FLOOR = 1e-8
SPARSITY = 0.5      # lam, in units of the whitened data term; 0.5-2 measured best on facs50
STEPS = 100         # warm-started FISTA steps; converged within 0.002 MAE of 400 on facs50


@dataclass
class BlendSolve:
    """The solve as its exported constants; `solve` computes exactly what the ONNX nodes do."""

    to_rhs: np.ndarray     # (inputs, shapes): x @ to_rhs + rhs_bias is the gradient's constant part / L
    rhs_bias: np.ndarray   # (shapes,)
    warm: np.ndarray       # (shapes, shapes): rhs @ warm is the unconstrained solution
    step: np.ndarray       # (shapes, shapes): I - H / L
    momentum: np.ndarray   # (steps,) FISTA's (t_k - 1) / t_k+1
    pull: float = 0.0      # lam / L, the sparsity pull inside rhs_bias (mapper calibration needs it apart)

    @classmethod
    def fit(cls, x: np.ndarray, w: np.ndarray, floor: float = NOISE_FLOOR, sparsity: float = SPARSITY,
            steps: int = STEPS) -> "BlendSolve":
        x = np.asarray(x, np.float64)
        w = np.asarray(w, np.float64)
        design = np.hstack([np.ones((len(w), 1)), w])
        coef, *_ = np.linalg.lstsq(design, x, rcond=None)
        x0, deltas = coef[0], coef[1:]
        residual = x - design @ coef
        covariance = residual.T @ residual / len(residual)
        # Few samples for many inputs: shrink the covariance toward its diagonal, or the solve trusts
        # directions where the training renders happened to leave no residual (320 samples of
        # 1,434 offsets: active error 0.174 unshrunk, 0.158 at 0.01-0.1; 16,000: best unshrunk)
        shrink = min(0.1, 0.01 * (x.shape[1] / len(x)) ** 2)
        covariance = (1 - shrink) * covariance + shrink * np.diag(np.diag(covariance))
        variance, vectors = np.linalg.eigh(covariance)
        whiten = vectors / np.sqrt(np.maximum(variance, variance.max() * floor))
        projected = deltas @ whiten                     # (shapes, inputs) in whitened units
        hessian = projected @ projected.T
        lipschitz = max(float(np.linalg.eigvalsh(hessian).max()), 1e-12)
        to_rhs = whiten @ projected.T / lipschitz       # x -> (b) / L, b = D S^-1 (x - x0)
        rhs_bias = (-x0 @ to_rhs) - sparsity / lipschitz
        t, momentum = 1.0, []
        for _ in range(steps):
            t_next = (1 + np.sqrt(1 + 4 * t * t)) / 2
            momentum.append((t - 1) / t_next)
            t = t_next
        return cls(to_rhs.astype(np.float32), rhs_bias.astype(np.float32),
                   # pinv: a shape no training render moved (or fewer coefficients than shapes)
                   # leaves the Hessian singular; the steps then settle what the warm start cannot
                   (lipschitz * np.linalg.pinv(hessian, hermitian=True)).astype(np.float32),
                   (np.eye(len(hessian)) - hessian / lipschitz).astype(np.float32),
                   np.asarray(momentum, np.float32), sparsity / lipschitz)

    def solve(self, x: np.ndarray) -> np.ndarray:
        """Weights in [0, 1] for rows of stage-1 coefficients (float32, as the ONNX graph)."""
        rhs = np.asarray(x, np.float32) @ self.to_rhs + self.rhs_bias
        z = np.clip(rhs @ self.warm, 0, 1)
        y = z
        for beta in self.momentum:
            z_next = np.clip(y @ self.step + rhs, 0, 1)
            y = z_next + beta * (z_next - z)
            z = z_next
        return z

    def onnx_nodes(self, source: str, target: str, prefix: str = "solve") -> tuple[list, list]:
        """(nodes, initializers) computing `target` = solve(`source`) in ONNX."""
        def name(s):
            return f"{prefix}_{s}"
        inits = [numpy_helper.from_array(a, name(n)) for a, n in
                 ((self.to_rhs, "to_rhs"), (self.rhs_bias, "rhs_bias"), (self.warm, "warm"), (self.step, "step"),
                  (np.float32(0.0), "lo"), (np.float32(1.0), "hi"))]
        lo, hi = name("lo"), name("hi")
        nodes = [helper.make_node("Gemm", [source, name("to_rhs"), name("rhs_bias")], [name("rhs")]),
                 helper.make_node("MatMul", [name("rhs"), name("warm")], [name("free")]),
                 helper.make_node("Clip", [name("free"), lo, hi], [name("z0")])]
        z, y = name("z0"), name("z0")
        for k, beta in enumerate(self.momentum):
            last = k == len(self.momentum) - 1
            z_next = target if last else name(f"z{k + 1}")
            nodes += [helper.make_node("MatMul", [y, name("step")], [name(f"g{k}")]),
                      helper.make_node("Add", [name(f"g{k}"), name("rhs")], [name(f"u{k}")]),
                      helper.make_node("Clip", [name(f"u{k}"), lo, hi], [z_next])]
            if not last:  # y = z_next + beta (z_next - z); the last step's y is never used
                inits.append(numpy_helper.from_array(np.float32(beta), name(f"beta{k}")))
                nodes += [helper.make_node("Sub", [z_next, z], [name(f"d{k}")]),
                          helper.make_node("Mul", [name(f"d{k}"), name(f"beta{k}")], [name(f"m{k}")]),
                          helper.make_node("Add", [z_next, name(f"m{k}")], [name(f"y{k + 1}")])]
                y = name(f"y{k + 1}")
            z = z_next
        if not len(self.momentum):
            nodes.append(helper.make_node("Identity", [z], [target]))
        return nodes, inits
