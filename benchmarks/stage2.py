"""Stage-2 accuracy by stage 1, side by side on the same renders; prints JSON.

    .venv/bin/python benchmarks/stage2.py [--rig graphs/rigs/facs50/rig.yaml] [--samples 20000]
        [--dense-samples 3500] [--eval-samples 1000] [--data saved.npz]

One data set rendered once with `regressor.geometry` + `scores: true` holds, per sample, the
landmark offsets and MediaPipe's 52 blendshape scores of the same face reading, so the three
stage-1 choices train on identical samples:
- `blendshapes`: the 52 scores (regressor.blendshapes);
- `geometry`: the 1,434 aligned landmark offsets (regressor.geometry);
- `geometry+scores`: both (regressor.geometry with scores: true).
Sections:
- `sparse`: `rig train`'s default sampling (augmented camera conditions), held-out MAE, active-weight
  MAE and the all-zeros / per-shape-mean / per-shape-median predictors, per camera condition;
- `dense`: the paper's protocol (every shape U(0, 1), rules by repair, frontal renders), trained on
  `--dense-samples` samples, MAE against the per-shape median (the paper: 0.07);
- `turned_head`: the best sparse mapper on fresh frontal renders and on renders with the head turned
  15 degrees (yaw), and the cost of the generic neutral (no reference) against the rig's neutral.
- `rename_baseline` (rigs whose shapes carry `arkit:` names): what a user gets without stage 2,
  `mapper.rename` of the 52 scores onto the rig's names (each shape takes its first ARKit
  score, so browInnerUp and cheekPuff feed both sides; clamped to [0, 1]), on the same held-out
  renders as the sparse mappers.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from facegraph.plugins.rigs.rig import load_rig
from facegraph.plugins.rigs.view import View
from facegraph.plugins.face.blendshapes import NAMES as SCORE_NAMES
from facegraph.plugins.training.trainer import (DataOptions, DataSet, TrainOptions, error_report, fit, make_dataset,
                                                split)

ROOT = Path(__file__).resolve().parents[1]
OFFSETS = 1434
VARIANTS = {"blendshapes": slice(OFFSETS, None), "geometry": slice(0, OFFSETS), "geometry+scores": slice(None)}


def subset(data: DataSet, columns: slice) -> DataSet:
    return replace(data, features=data.features[:, columns])


def summary(held: dict) -> dict:
    keys = ("mae", "mae_active", "baseline_zeros_mae", "baseline_mean_mae", "baseline_median_mae", "samples")
    out = {k: held.get(k) for k in keys}
    if "by_condition" in held:
        out["by_condition"] = {k: v["mae_active"] for k, v in held["by_condition"].items()}
    return out


def data_options(args, **changes) -> DataOptions:
    return DataOptions(regressor="geometry", regressor_config={"scores": True}, workers=args.workers,
                       progress=not args.quiet, **changes)


def compare(rig, data: DataSet, options: TrainOptions) -> tuple[dict, dict]:
    results, models = {}, {}
    for name, columns in VARIANTS.items():
        started = time.monotonic()
        result, held, _ = fit(subset(data, columns), options, rig.names, rig.threshold)
        results[name] = {**summary(held), "train_s": round(time.monotonic() - started, 1),
                         "epochs": result.epochs_run}
        models[name] = result.model
    return results, models


def score(model, data: DataSet, columns: slice, rig) -> dict:
    pred = np.clip(model.predict(data.features[:, columns]), 0, 1)
    return summary(error_report(pred, data.weights, rig.names, rig.threshold))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rig", default=str(ROOT / "graphs" / "rigs" / "facs50" / "rig.yaml"))
    parser.add_argument("--samples", type=int, default=20000)
    parser.add_argument("--dense-samples", type=int, default=3500, help="training samples of the dense protocol")
    parser.add_argument("--eval-samples", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--data", help="reuse a sparse data set saved by an earlier run (--save-data)")
    parser.add_argument("--save-data", help="save the sparse data set here")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args()
    rig = load_rig(args.rig)
    options = TrainOptions(progress=False)
    out: dict = {"rig": rig.name, "machine": {"cpus": os.cpu_count(), "load_average_start": os.getloadavg()}}

    if args.data:
        sparse = DataSet.load(args.data)
    else:
        sparse = make_dataset(rig, data_options(args, samples=args.samples, augment=True))
        if args.save_data:
            sparse.save(args.save_data)
    out["sparse"], models = compare(rig, sparse, options)
    out["sparse"]["samples"] = {"used": len(sparse.weights), "no_face": sparse.dropped,
                                "render_stage1_per_s": sparse.seconds.get("samples_per_s")}

    if any(shape.arkit for shape in rig.shapes):   # a shape without an ARKit name gets 0
        _, _, test = split(len(sparse.weights), options.val_fraction, options.test_fraction, options.seed)
        scores = np.hstack([sparse.features[test][:, OFFSETS:], np.zeros((len(test), 1), np.float32)])
        index = [SCORE_NAMES.index(shape.arkit[0]) if shape.arkit else -1 for shape in rig.shapes]
        renamed = np.clip(scores[:, index], 0, 1)
        out["rename_baseline"] = summary(error_report(renamed, sparse.weights[test], rig.names, rig.threshold))

    if args.dense_samples:
        drawn = int(round(args.dense_samples / (1 - options.val_fraction - options.test_fraction)))
        dense = make_dataset(rig, data_options(args, samples=drawn, sampling="dense", seed=11))
        out["dense"], _ = compare(rig, dense, options)
        out["dense"]["samples"] = {"drawn": drawn, "train": args.dense_samples, "no_face": dense.dropped,
                                   "paper": {"mae": 0.07, "trivial": 0.25}}

    if args.eval_samples:
        best = min(("geometry", "geometry+scores"), key=lambda n: out["sparse"][n]["mae_active"])
        fresh = dict(samples=args.eval_samples, seed=1_000_003)
        frontal = make_dataset(rig, data_options(args, **fresh))
        turned = make_dataset(rig, data_options(args, **fresh, view=View(yaw=15)))
        generic = make_dataset(rig, data_options(args, **fresh, neutral="generic"))
        out["turned_head"] = {"mapper": best, "frontal": score(models[best], frontal, VARIANTS[best], rig),
                              "yaw_15": score(models[best], turned, VARIANTS[best], rig),
                              "frontal_generic_neutral": score(models[best], generic, VARIANTS[best], rig),
                              "blendshapes_frontal": score(models["blendshapes"], frontal, VARIANTS["blendshapes"], rig),
                              "blendshapes_yaw_15": score(models["blendshapes"], turned, VARIANTS["blendshapes"], rig)}
    out["machine"]["load_average_end"] = os.getloadavg()
    json.dump(out, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
