"""Check the ict52 rig against the real face tracker: detection rate and per-shape blendshape response.

    .venv/bin/python graphs/rigs/ict52/check_tracker.py [--samples 200] [--views 100] [--json tracker_check.json]

Renders the rig (256x256) at random weights drawn like training data
(plugins/training/sampling.py: 1-6 active shapes at U(0.15, 1), a few neutral samples, the rig's
FACS exclusion rules) and counts the renders in which the tracker (plugins/face FaceLandmarker,
MediaPipe-equivalent, image mode) finds the face; every miss is listed with its weights.
`--views N` repeats that under training's random head turns, framing, light and background
(plugins/rigs/view.py). Then renders each shape alone at weight 1 and lists the ARKit scores
that moved most against the neutral render, and whether the shape's `arkit` hint moved by > 0.1
("stage 1 reads it"); a shape that is not read but moves other scores by > 0.1 is listed under
shapes_not_read_but_seen (a mapper can still learn it from those).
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
from facegraph.plugins.training.sampling import sample_weights

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rig", default=str(HERE / "rig.yaml"))
    parser.add_argument("--samples", type=int, default=200)
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--views", type=int, default=0, metavar="N",
                        help="also N renders at random weights under training's random head turns, framing, "
                             "light and background (plugins/rigs/view.py sample_views), counted separately")
    parser.add_argument("--json", help="write the full report here")
    args = parser.parse_args(argv)

    from facegraph.values.arkit import NAMES
    from facegraph.plugins.face.mediapipe.pipeline import FaceLandmarker

    rig = load_rig(args.rig)
    renderer = Renderer.for_rig(rig, args.size)
    tracker = FaceLandmarker(threads=1, tracking=False, pose=False)
    names = list(NAMES)
    timing = {"render": 0.0, "track": 0.0}

    def track(weights, view=None):
        start = time.perf_counter()
        image = renderer.render(weights) if view is None else renderer.render(weights, view)
        middle = time.perf_counter()
        faces = tracker.process(image)
        timing["render"] += middle - start
        timing["track"] += time.perf_counter() - middle
        return faces[0].blendshapes if faces else None

    samples = sample_weights(rig.names, rig.rules, args.samples, seed=args.seed, threshold=rig.threshold)
    assert not any(rig.violations(w) for w in samples.weights)
    missed = []
    for w in samples.weights:
        if track(w) is None:
            missed.append({rig.names[i]: round(float(w[i]), 3) for i in np.flatnonzero(w)})
    found = args.samples - len(missed)
    report = {"rig": rig.name, "size": args.size, "samples": args.samples, "detected": found,
              "detection_rate": found / args.samples, "missed": missed,
              "sampler_rejection_rate": round(samples.rejection_rate, 3),
              "ms_per_render": round(1000 * timing["render"] / args.samples, 1),
              "ms_per_track": round(1000 * timing["track"] / args.samples, 1)}
    if args.views:
        from facegraph.plugins.rigs.view import sample_views

        turned = sample_weights(rig.names, rig.rules, args.views, seed=args.seed + 1, threshold=rig.threshold)
        views = sample_views(args.views, args.seed + 1, frontal_fraction=0.0)
        lost = [dict(weights={rig.names[i]: round(float(w[i]), 3) for i in np.flatnonzero(w)}, view=v.to_json())
                for w, v in zip(turned.weights, views) if track(w, v) is None]
        report["views"] = {"samples": args.views, "detected": args.views - len(lost), "missed": lost}
    neutral = track(np.zeros(len(rig.names), np.float32))
    report["neutral_detected"] = neutral is not None
    if neutral is not None:
        report["neutral_top"] = {names[i]: round(float(neutral[i]), 3) for i in np.argsort(-neutral)[:6]}
    shapes = shape_responses(rig, track, names, neutral)
    read = [name for name, entry in shapes.items() if entry.get("responds")]
    report["shapes_read"] = read
    report["shapes_not_read"] = [s for s in rig.names if s not in read]
    report["shapes_not_read_but_seen"] = {s: shapes[s]["top"] for s in report["shapes_not_read"]
                                          if shapes[s].get("max_change", 0) > 0.1}
    report["shapes"] = shapes
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    print(f"face found in {found}/{args.samples} renders (render {report['ms_per_render']} ms, tracker "
          f"{report['ms_per_track']} ms each); {len(read)}/{len(rig.shapes)} shapes move their ARKit hint by > 0.1, "
          f"{len(report['shapes_not_read_but_seen'])} more move other scores by > 0.1")
    for name, entry in shapes.items():
        mark = "ok " if entry.get("responds") else "-- "
        print(f"  {name:16s} {mark} hint {entry.get('hint')}  top {entry.get('top')}")
    if neutral is not None:
        print("neutral top:", report["neutral_top"])
    if args.views:
        print(f"with random views: face found in {report['views']['detected']}/{args.views} renders")
    for m in missed:
        print("missed:", m)
    return 0


if __name__ == "__main__":
    sys.exit(main())
