"""Random rig weights for training, sparsified like real expressions and filtered by FACS rules.

A sample activates a few shapes (real expressions engage a handful of action units, not
all fifty at once) at random strengths; a sample that breaks an exclusion rule (two
shapes that cannot act together, such as mouth-left with mouth-right, or lip-press with
jaw-drop) is rejected and redrawn, as in Bai et al. The rejection rate is reported.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from facegraph.plugins.rigs.rig import ExclusionRule


@dataclass
class SampleSet:
    weights: np.ndarray  # (n, shapes) float32 in [0, 1]
    drawn: int
    rejected: int

    @property
    def rejection_rate(self) -> float:
        return self.rejected / self.drawn if self.drawn else 0.0


def sample_weights(names: Sequence[str], rules: Sequence[ExclusionRule], count: int, seed: int = 0,
                   min_active: int = 1, max_active: int = 6, threshold: float = 0.05,
                   neutral_fraction: float = 0.03) -> SampleSet:
    """Draw `count` valid samples over `names`.

    Each sample picks k ~ U{min_active..max_active} shapes with strengths U(0.15, 1);
    a small `neutral_fraction` of samples are all zeros, so the mapper learns neutral.
    """
    unknown = sorted({s for r in rules for s in r.shapes} - set(names))
    if unknown:
        raise ValueError(f"exclusion rules name shapes the rig does not have: {', '.join(unknown)}")
    rng = np.random.default_rng(seed)
    out = np.zeros((count, len(names)), np.float32)
    drawn = rejected = 0
    n = 0
    while n < count:
        drawn += 1
        if rng.random() < neutral_fraction:
            n += 1  # the row stays zero
            continue
        k = int(rng.integers(min_active, min(max_active, len(names)) + 1))
        chosen = rng.choice(len(names), size=k, replace=False)
        strengths = rng.uniform(0.15, 1.0, size=k)
        active = {names[i] for i, s in zip(chosen, strengths) if s > threshold}
        if any(rule.violated(active) for rule in rules):
            rejected += 1
            continue
        out[n, chosen] = strengths
        n += 1
    return SampleSet(out, drawn, rejected)


def dense_weights(names: Sequence[str], rules: Sequence[ExclusionRule], count: int, seed: int = 0) -> SampleSet:
    """The paper's protocol: every shape U(0, 1), then the FACS rules applied by repair.

    In each exclusion group only `max_active` of its shapes, chosen at random, keep their value;
    the others are set to 0 (rejecting such dense samples would reject nearly all of them).
    Nothing is rejected, so `drawn == count`.
    """
    index = {n: i for i, n in enumerate(names)}
    unknown = sorted({s for r in rules for s in r.shapes} - set(index))
    if unknown:
        raise ValueError(f"exclusion rules name shapes the rig does not have: {', '.join(unknown)}")
    rng = np.random.default_rng(seed)
    out = rng.uniform(0.0, 1.0, (count, len(names))).astype(np.float32)
    for row in out:
        for rule in rules:
            members = [index[s] for s in rule.shapes]
            if len(members) > rule.max_active:
                keep = set(rng.choice(members, size=rule.max_active, replace=False).tolist())
                row[[m for m in members if m not in keep]] = 0.0
    return SampleSet(out, count, 0)
