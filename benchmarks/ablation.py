"""The paper's Table 1 on the facs50 sample rig with our stage 1: MAE per mapper setting; prints JSON.

    .venv/bin/facegraph rig train graphs/rigs/facs50/rig.yaml --samples 20000 \
        --out /tmp/m.onnx --save-data /tmp/facs50_data.npz        # render the data set once
    .venv/bin/python benchmarks/ablation.py --data /tmp/facs50_data.npz [--epochs 300]

Settings (Bai et al., Table 1): hidden 100 / 256 / 384 with ReLU (+ Clamp), LeakyReLU 256
with and without Clamp(0, 1), trained with torch.clamp's exact gradient as the paper's PyTorch
code would; then `rig train`'s default, the same network with the straight-through clamp
gradient. Every setting trains on the same train split, stops early on the same validation split and is scored on the same held-out test split (trainer.split).
References measured in the same run: the trivial predictors (all zeros; the training mean per
shape) and a least-squares linear map (what mapper.linear can do), so the MLP's gain is visible.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from facegraph.plugins.training.mlp_fit import MLPConfig, train
from facegraph.plugins.training.trainer import DataSet, error_report, split

SETTINGS = [  # the paper's rows train as PyTorch does (torch.clamp's exact gradient); the last row is our default
    {"name": "relu-100-clamp", "hidden": 100, "activation": "relu", "clamp": True, "clamp_gradient": "exact"},
    {"name": "relu-256-clamp", "hidden": 256, "activation": "relu", "clamp": True, "clamp_gradient": "exact"},
    {"name": "relu-384-clamp", "hidden": 384, "activation": "relu", "clamp": True, "clamp_gradient": "exact"},
    {"name": "leaky-256-clamp", "hidden": 256, "activation": "leaky_relu", "clamp": True, "clamp_gradient": "exact"},
    {"name": "leaky-256-noclamp", "hidden": 256, "activation": "leaky_relu", "clamp": False, "clamp_gradient": "exact"},
    {"name": "leaky-256-clamp-through", "hidden": 256, "activation": "leaky_relu", "clamp": True,
     "clamp_gradient": "through"},
]
PAPER = {"leaky-256-clamp": 0.07}  # the paper's chosen setting; its MAE on their 50-shape FACS rig


def summary(report: dict) -> dict:
    return {k: report[k] for k in ("mae", "mae_active", "mae_inactive", "rmse")}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="data set from `facegraph rig train --save-data`")
    parser.add_argument("--epochs", type=int, default=300)
    parser.add_argument("--patience", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", nargs="*", help="setting names to run (default: all)")
    args = parser.parse_args(argv)

    data = DataSet.load(args.data)
    names, threshold = data.meta["shapes"], 0.05
    tr, va, te = split(len(data.weights), 0.1, 0.1, args.seed)
    x, y = data.features, data.weights
    out = {"data": args.data, "rig": data.meta.get("rig"), "renderer": data.meta.get("renderer"),
           "samples": {"train": len(tr), "validation": len(va), "test": len(te)}, "epochs": args.epochs,
           "references": {}, "settings": []}
    mean = y[tr].mean(0)
    ref = error_report(np.broadcast_to(mean, y[te].shape), y[te], names, threshold, mean)
    out["references"]["baseline_zeros_mae"] = ref["baseline_zeros_mae"]
    out["references"]["baseline_mean"] = summary(ref)
    t0 = time.monotonic()
    design = np.hstack([x[tr], np.ones((len(tr), 1), np.float32)])
    coef, *_ = np.linalg.lstsq(design, y[tr], rcond=None)
    linear = np.clip(np.hstack([x[te], np.ones((len(te), 1), np.float32)]) @ coef, 0, 1)
    out["references"]["linear_least_squares_clamped"] = {**summary(error_report(linear, y[te], names, threshold)),
                                                          "seconds": round(time.monotonic() - t0, 2)}
    for setting in SETTINGS:
        if args.only and setting["name"] not in args.only:
            continue
        config = MLPConfig(hidden=setting["hidden"], activation=setting["activation"], clamp=setting["clamp"],
                           clamp_gradient=setting["clamp_gradient"], epochs=args.epochs, patience=args.patience,
                           seed=args.seed)
        result = train(x[tr], y[tr], x[va], y[va], config)
        # Without Clamp in the network, the raw output is scored as the network gives it (the paper's
        # point: the clamp is part of the model); the clipped score is given too.
        raw = result.model.predict(x[te])
        entry = {**setting, **summary(error_report(raw, y[te], names, threshold)),
                 "mae_if_clipped": round(float(np.abs(np.clip(raw, 0, 1) - y[te]).mean()), 4),
                 "validation_mae": round(result.val_mae, 4), "epochs_run": result.epochs_run,
                 "best_epoch": result.best_epoch, "train_seconds": round(result.seconds, 1),
                 "paper_mae": PAPER.get(setting["name"])}
        out["settings"].append(entry)
        print(f"{setting['name']}: MAE {entry['mae']} (active {entry['mae_active']}) in {entry['train_seconds']} s",
              file=sys.stderr)
    best = min(out["settings"], key=lambda e: e["mae"]) if out["settings"] else None
    out["best"] = best and {"name": best["name"], "mae": best["mae"]}
    json.dump(out, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
