"""Stage-2 accuracy by stage 1, side by side on the same renders; prints JSON.

    .venv/bin/python benchmarks/stage2.py [--rig graphs/rigs/facs50/rig.yaml] [--samples 20000]
        [--dense-samples 3500] [--eval-samples 1000] [--data saved.npz]

One data set rendered once with `regressor.geometry` + `scores: true` holds, per sample, the
landmark offsets and MediaPipe's 52 blendshape scores of the same face reading, so the three
stage-1 choices train on identical samples:
- `blendshapes`: the 52 scores (regressor.blendshapes);
- `geometry`: the 1,434 aligned landmark offsets (regressor.geometry);
- `geometry+scores`: both (regressor.geometry with scores: true).
and each stage 1 feeds the mapper kinds of `rig train --mapper`: `mlp` (the paper's network on the
coefficients), `solve` (the blendshape solve alone, plugins/training/blend_solve.py) and
`solve+mlp` (the solve feeding the network, the default); rows are named `STAGE1/MAPPER`.
Sections:
- `sparse`: `rig train`'s default sampling (augmented camera conditions), held-out MAE, active-weight
  MAE and the all-zeros / per-shape-mean / per-shape-median predictors, per camera condition;
- `sparse_frontal` (with `--frontal-samples N`): the same on frontal renders only (`--no-augment`);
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
# (stage 1, mapper kind) pairs compared; the first version was blendshapes/mlp, the default is geometry/solve+mlp
ROWS = (("blendshapes", "mlp"), ("geometry", "mlp"), ("geometry+scores", "mlp"),
        ("geometry", "solve"), ("geometry", "solve+mlp"), ("geometry+scores", "solve+mlp"))


def subset(data: DataSet, columns: slice) -> DataSet:
    return replace(data, features=data.features[:, columns])


def summary(held: dict) -> dict:
    keys = ("mae", "mae_active", "baseline_zeros_mae", "baseline_mean_mae", "baseline_median_mae", "samples")
    out = {k: held.get(k) for k in keys}
    if "by_condition" in held:
        out["by_condition"] = {k: v["mae_active"] for k, v in held["by_condition"].items()}
    return out


def load_saved(path: str, mirror: bool) -> DataSet:
    """A data set saved by an earlier run, read the way this run reads (the other sets are rendered here)."""
    data = DataSet.load(path)
    read = bool(data.meta.get("mirror"))
    if read != mirror:
        sys.exit(f"benchmarks: {path}: read {'with' if read else 'without'} mirror averaging, but this run reads "
                 f"{'with' if mirror else 'without'} (--{'' if read else 'no-'}mirror)")
    return data


def data_options(args, **changes) -> DataOptions:
    return DataOptions(regressor="geometry", regressor_config={"scores": True}, workers=args.workers,
                       progress=not args.quiet, mirror=args.mirror, **changes)


def compare(rig, data: DataSet, options: TrainOptions) -> tuple[dict, dict]:
    results, models = {}, {}
    for stage1, kind in ROWS:
        started = time.monotonic()
        fitted, held, _ = fit(subset(data, VARIANTS[stage1]), replace(options, mapper=kind), rig.names,
                              rig.threshold)
        name = f"{stage1}/{kind}"
        results[name] = {**summary(held), "train_s": round(time.monotonic() - started, 1),
                         "epochs": fitted.mlp.epochs_run if fitted.mlp is not None else None}
        models[name] = fitted
    return results, models


def score(model, data: DataSet, name: str, rig) -> dict:
    pred = np.clip(model.predict(data.features[:, VARIANTS[name.split("/")[0]]]), 0, 1)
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
    parser.add_argument("--frontal-samples", type=int, default=0,
                        help="also a sparse data set of frontal renders only (rig train --no-augment)")
    parser.add_argument("--frontal-data", help="reuse a frontal data set saved by an earlier run")
    parser.add_argument("--save-frontal-data", help="save the frontal data set here")
    parser.add_argument("--mirror", action=argparse.BooleanOptionalAction, default=True,
                        help="face mesh mirror averaging, as `rig train` (default on)")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args()
    rig = load_rig(args.rig)
    options = TrainOptions(progress=False)
    out: dict = {"rig": rig.name, "mirror": args.mirror,
                 "machine": {"cpus": os.cpu_count(), "load_average_start": os.getloadavg()}}

    if args.data:
        sparse = load_saved(args.data, args.mirror)
    else:
        sparse = make_dataset(rig, data_options(args, samples=args.samples, augment=True))
        if args.save_data:
            sparse.save(args.save_data)
    out["sparse"], models = compare(rig, sparse, options)
    out["sparse"]["samples"] = {"used": len(sparse.weights), "no_face": sparse.dropped,
                                "render_stage1_per_s": sparse.seconds.get("samples_per_s")}

    if args.frontal_samples or args.frontal_data:
        if args.frontal_data:
            front = load_saved(args.frontal_data, args.mirror)
        else:
            front = make_dataset(rig, data_options(args, samples=args.frontal_samples, augment=False, seed=5))
            if args.save_frontal_data:
                front.save(args.save_frontal_data)
        out["sparse_frontal"], _ = compare(rig, front, options)
        out["sparse_frontal"]["samples"] = {"used": len(front.weights), "no_face": front.dropped}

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
        fresh = dict(samples=args.eval_samples, seed=1_000_003)
        frontal = make_dataset(rig, data_options(args, **fresh))
        turned = make_dataset(rig, data_options(args, **fresh, view=View(yaw=15)))
        generic = make_dataset(rig, data_options(args, **fresh, neutral="generic"))
        out["turned_head"] = {name: {"frontal": score(models[name], frontal, name, rig),
                                     "yaw_15": score(models[name], turned, name, rig),
                                     "frontal_generic_neutral": score(models[name], generic, name, rig)}
                              for name in ("geometry/solve+mlp", "geometry/solve", "geometry/mlp", "blendshapes/mlp")}
    out["machine"]["load_average_end"] = os.getloadavg()
    json.dump(out, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
