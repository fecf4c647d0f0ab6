"""Per-frame cost of stage 1 + mapper: regressor.geometry with its mapper against regressor.appearance with its
mapper, on the same faces, interleaved in one run on one thread; prints JSON.

    .venv/bin/python benchmarks/stage1_cost.py [--geometry-mapper OLD.onnx] [--appearance-mapper NEW.onnx]
        [--frames 200] [--rounds 5]

The landmarks are read once beforehand (the face mesh is the same for both); what is timed is what
differs: the regressor's run (alignment, offsets; the crop's warp and HOG for appearance) and the
mapper's run (mapper.mlp's backend on the file). Rounds alternate the two so a load change on the
machine hits both; the JSON has each round's median and the overall medians and their difference.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rig", default=str(ROOT / "graphs" / "rigs" / "facs50" / "rig.yaml"))
    parser.add_argument("--geometry-mapper", required=True, help="a mapper trained on regressor.geometry")
    parser.add_argument("--appearance-mapper", default=str(ROOT / "graphs" / "rigs" / "facs50" / "mapper.onnx"))
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import cv2
    from threadpoolctl import threadpool_limits

    from facegraph.plugins.mappers.mapper_files import load_onnx_mapper
    from facegraph.plugins.rigs.render import Renderer
    from facegraph.plugins.rigs.rig import load_rig
    from facegraph.plugins.training.sampling import sample_weights
    from facegraph.plugins.training.stage1 import Stage1

    cv2.setNumThreads(1)
    rig = load_rig(args.rig)
    renderer = Renderer.for_rig(rig, 256)
    weights = sample_weights(rig.names, rig.rules, args.frames, seed=3, threshold=rig.threshold).weights
    sides = {}
    for name, mapper_path in (("geometry", args.geometry_mapper), ("appearance", args.appearance_mapper)):
        stage1 = Stage1.create(name, mirror=True, pose=False)
        stage1.use_neutral(renderer.render(np.zeros(len(rig.names), np.float32)))
        sides[name] = (stage1.regressor, load_onnx_mapper(mapper_path))
    reader = Stage1.create("appearance", mirror=True, pose=False)   # frame + landmarks: both regressors' input
    faces = [face for face in (reader.face_input(renderer.render(w)) for w in weights) if face is not None]
    rounds = {name: [] for name in sides}
    with threadpool_limits(1):
        for _ in range(args.rounds):
            for name, (regressor, mapper) in sides.items():
                times = []
                for face in faces:
                    start = time.perf_counter()
                    mapper.run(np.asarray(regressor.run(face).values, np.float32))
                    times.append(time.perf_counter() - start)
                rounds[name].append(round(1000 * statistics.median(times), 4))
    medians = {name: statistics.median(v) for name, v in rounds.items()}
    json.dump({"frames": len(faces), "rounds_ms": rounds, "median_ms": medians,
               "appearance_minus_geometry_ms": round(medians["appearance"] - medians["geometry"], 4),
               "mappers": {"geometry": args.geometry_mapper, "appearance": args.appearance_mapper},
               "backends": {name: mapper.backend for name, (_, mapper) in sides.items()},
               "load_average": os.getloadavg() if hasattr(os, "getloadavg") else None}, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
