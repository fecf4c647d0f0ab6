"""Check the sample rig against the real face tracker: detection rate and per-shape blendshape response.

    .venv/bin/python graphs/rigs/facs50/check_tracker.py [--samples 300] [--json report.json]

Renders the rig (256x256) at random sparse weights that obey its FACS rules and counts how
often the tracker (plugins/face FaceLandmarker, MediaPipe-equivalent, image mode) finds the
face. Then renders each shape alone at weight 1 and lists the ARKit blendshapes that moved
most against the neutral render, and whether the shape's `arkit` hint (or, in an ARKit-named
rig such as arkit52.yaml, the coefficient of the shape's own name) moved by > 0.1.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from facegraph.plugins.rigs.render import Renderer
from facegraph.plugins.rigs.rig import load_rig
from facegraph.plugins.rigs.tracker_check import shape_responses

HERE = Path(__file__).resolve().parent


def random_weights(rig, count: int, rng: np.random.Generator, max_active: int = 5) -> np.ndarray:
    """Sparse random weights (1..max_active shapes at U(0.2, 1)) that break no exclusion rule."""
    out = []
    while len(out) < count:
        w = np.zeros(len(rig.names), np.float32)
        k = int(rng.integers(1, max_active + 1))
        w[rng.choice(len(w), k, replace=False)] = rng.uniform(0.2, 1.0, k)
        if not rig.violations(w):
            out.append(w)
    return np.stack(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rig", default=str(HERE / "rig.yaml"))
    parser.add_argument("--samples", type=int, default=300)
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", help="write the full report here")
    args = parser.parse_args(argv)

    from facegraph.values.arkit import NAMES as BLENDSHAPE_NAMES
    from facegraph.plugins.face.mediapipe.pipeline import FaceLandmarker

    rig = load_rig(args.rig)
    renderer = Renderer.for_rig(rig, args.size)
    tracker = FaceLandmarker(threads=1, tracking=False, pose=False)
    names = [n for n in BLENDSHAPE_NAMES]

    def track(weights):
        faces = tracker.process(renderer.render(weights))
        return faces[0].blendshapes if faces else None

    rng = np.random.default_rng(args.seed)
    samples = random_weights(rig, args.samples, rng)
    start = time.perf_counter()
    found = sum(track(w) is not None for w in samples)
    elapsed = time.perf_counter() - start
    neutral = track(np.zeros(len(rig.names)))
    report = {"rig": rig.name, "samples": args.samples, "detected": found,
              "detection_rate": found / args.samples, "seconds_per_sample": elapsed / args.samples,
              "neutral_detected": neutral is not None, "shapes": {}}
    if neutral is not None:
        report["neutral_top"] = {names[i]: round(float(neutral[i]), 3) for i in np.argsort(-neutral)[:6]}
    report["shapes"] = shape_responses(rig, track, names, neutral)
    responding = sum(bool(entry.get("responds")) for entry in report["shapes"].values())
    report["shapes_responding_to_hint"] = responding
    text = json.dumps(report, indent=1)
    if args.json:
        Path(args.json).write_text(text + "\n", encoding="utf-8")
    print(f"detection rate {found}/{args.samples} = {found / args.samples:.3f}; "
          f"{responding}/{len(rig.shapes)} shapes move their ARKit hint by > 0.1")
    for name, entry in report["shapes"].items():
        print(f"  {name:10s} {'ok ' if entry.get('responds') else '-- '} hint {entry.get('hint')}  top {entry.get('top')}")
    if neutral is not None:
        print("neutral top:", report["neutral_top"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
