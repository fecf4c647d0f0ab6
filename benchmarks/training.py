"""Data-set speed of stage-2 training: samples/s of each route on a rig; prints JSON.

    .venv/bin/python benchmarks/training.py [--rig graphs/rigs/ict52/rig.yaml] [--samples 1000]
        [--regressor geometry]

Routes on the same samples and camera conditions (augmented as `rig train` draws them) in one
run: builtin render + full image stage 1 with 2 worker processes (what `rig train` uses here),
the same with 1 process (the reference: what the pool buys), and, for a rig with a landmark map,
the geometric fast path (projected mesh landmarks, frontal). Pool start-up (spawning the workers,
loading models, the neutral render) is included. Also the training time of the paper's network
on N samples for a given epoch count, and the load average (the machine is shared).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from facegraph.plugins.rigs.rig import load_rig
from facegraph.plugins.rigs.view import sample_views
from facegraph.plugins.training.dataset import build_features
from facegraph.plugins.training.mlp_fit import MLPConfig, train
from facegraph.plugins.training.sampling import sample_weights
from facegraph.plugins.training.stage1 import resolve

FACS50 = Path(__file__).resolve().parents[1] / "graphs" / "rigs" / "facs50" / "rig.yaml"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rig", default=str(FACS50))
    parser.add_argument("--regressor", default="geometry")
    parser.add_argument("--samples", type=int, default=1000)
    parser.add_argument("--train-epochs", type=int, default=20, help="epochs of the training-speed run")
    parser.add_argument("--mirror", action=argparse.BooleanOptionalAction, default=True,
                        help="face mesh mirror averaging, as `rig train` reads its renders (default on)")
    args = parser.parse_args(argv)
    rig = load_rig(args.rig)
    info = resolve(args.regressor)
    weights = sample_weights(rig.names, rig.rules, args.samples, seed=11).weights
    views = sample_views(args.samples, 11)
    out = {"rig": rig.name, "regressor": info.name, "samples": args.samples, "mirror": args.mirror, "cpus": os.cpu_count(),
           "load_average_before": os.getloadavg()}
    routes = [("builtin_2_workers", "builtin", 2), ("builtin_1_process", "builtin", 1)]
    if rig.landmarks is not None and rig.landmarks.scheme == "mediapipe478":
        routes.append(("geometric", "geometric", 1))
    for name, route, workers in routes:
        feats = build_features(rig, weights, info, route, workers=workers,
                               views=views if route == "builtin" else None, mirror=args.mirror)
        out[name] = {"samples_per_s": round(args.samples / feats.seconds, 1), "seconds": round(feats.seconds, 2),
                     "no_face": feats.dropped}
        print(f"{name}: {out[name]['samples_per_s']} samples/s", file=sys.stderr)
    x, y = feats.features, weights
    start = time.monotonic()
    result = train(x, y, x[:100], y[:100], MLPConfig(epochs=args.train_epochs, patience=10 ** 6))
    per_epoch = (time.monotonic() - start) / result.epochs_run
    out["training"] = {"seconds_per_epoch": round(per_epoch, 4), "samples": len(x),
                       "projected_20000_samples_300_epochs_s": round(per_epoch * 300 * 16000 / len(x), 1)}
    out["load_average_after"] = os.getloadavg()
    json.dump(out, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
