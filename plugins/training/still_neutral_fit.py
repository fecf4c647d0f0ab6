"""Fit the still-neutral model (plugins/face/still_neutral.py) from renders of the sample rigs on varied people.

    .venv/bin/python -m facegraph.plugins.training.still_neutral_fit [--people 500] [--expressions 1500]
        [--out plugins/face/data/still_neutral.npz]

For each rig (facs50, ict52): `--people` varied people (rigs/people.py, strength 1.5, a seed stream of
their own: neither training's nor the held-out performers'), each rendered neutral in a random view and
read against the generic face (the identities); and `--expressions` random sparse expressions on
varied people, each read against its person's neutral (head frontal, the same camera) (the expressions). Read as the
graphs read (face mesh mirror averaging). Prints what it wrote and how long each part took.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from facegraph.plugins.face.still_neutral import DEFAULT_PATH, build_still_neutral

STREAM = 0x9E2
ROOT = Path(__file__).resolve().parents[2]
RIGS = ("graphs/rigs/facs50/rig.yaml", "graphs/rigs/ict52/rig.yaml")


def offsets(rig_path: str, people: int, expressions: int, workers: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    from facegraph.plugins.rigs.rig import load_rig
    from facegraph.plugins.rigs.view import sample_views

    from facegraph.plugins.training.dataset import PeopleSpec, build_features
    from facegraph.plugins.training.sampling import sample_weights
    from facegraph.plugins.training.stage1 import resolve

    rig = load_rig(rig_path)
    info = resolve("geometry", still_neutral=False)   # the identities: read against the generic face itself
    zeros = np.zeros((people, len(rig.names)), np.float32)
    faces = build_features(rig, zeros, info, workers=workers, views=sample_views(people, seed), neutral="generic",
                           people=PeopleSpec(1.5, 1, STREAM, first=seed * 100_000), mirror=True)
    weights = sample_weights(rig.names, rig.rules, expressions, seed, threshold=rig.threshold).weights
    groups = -(-expressions // 4)
    views = [v for v in sample_views(groups, seed + 1) for _ in range(4)][:expressions]
    moved = build_features(rig, weights, info, workers=workers, views=views,
                           people=PeopleSpec(1.0, 4, STREAM, first=seed * 100_000 + 50_000), mirror=True)
    return faces.features[faces.found], moved.features[moved.found]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--people", type=int, default=500, help="people per rig (default 500)")
    parser.add_argument("--expressions", type=int, default=1500, help="expressions per rig (default 1500)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=str(DEFAULT_PATH))
    args = parser.parse_args(argv)
    started = time.monotonic()
    identities, expressions = [], []
    for k, rig in enumerate(RIGS):
        ids, exs = offsets(str(ROOT / rig), args.people, args.expressions, args.workers, seed=k + 1)
        identities.append(ids)
        expressions.append(exs)
    model = build_still_neutral(np.vstack(identities), np.vstack(expressions))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    model.save(args.out)
    print(f"wrote {args.out}: {sum(map(len, identities))} people, {sum(map(len, expressions))} expressions, "
          f"rank {model.basis.shape[1]}, {time.monotonic() - started:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
