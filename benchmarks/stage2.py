"""Stage-2 accuracy by stage 1, side by side on the same renders; prints JSON.

    .venv/bin/python benchmarks/stage2.py [--rig graphs/rigs/facs50/rig.yaml] [--samples 20000]
        [--dense-samples 3500] [--eval-samples 1000] [--data saved.npz]

One data set rendered once with `regressor.appearance` + `scores: true` holds, per sample, the
landmark offsets, the appearance values (HOG of the aligned crop minus the neutral's) and
MediaPipe's 52 blendshape scores of the same face reading, so the stage-1 choices train on
identical samples:
- `blendshapes`: the 52 scores (regressor.blendshapes);
- `geometry`: the 1,434 aligned landmark offsets (regressor.geometry);
- `geometry+scores`: both (regressor.geometry with scores: true);
- `appearance`: the offsets and the 1,764 appearance values (regressor.appearance).
Training renders are on varied people (`--people`, as `rig train`; 0: the rig's own face).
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
- `performers` (with `--performers N`): the sparse mappers on faces other than the rig, 300 (`--per-performer`)
  frontal expressions each, each read against its own neutral: for ict52 with `--identities`
  (ict_identities.npz beside ict_facekit.npz), people of the FaceKit's identity model at coefficients
  drawn in +-3; otherwise varied people (rigs/people.py) of a seed stream training never draws;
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
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from facegraph.plugins.rigs.rig import load_rig
from facegraph.plugins.rigs.view import View
from facegraph.values.arkit import NAMES as SCORE_NAMES
from facegraph.plugins.rigs.people import PERFORMER_STREAM
from facegraph.plugins.training.dataset import PeopleSpec
from facegraph.plugins.training.trainer import (DataOptions, DataSet, TrainOptions, error_report, fit, make_dataset,
                                                split)

ROOT = Path(__file__).resolve().parents[1]
OFFSETS = 1434
LOOKS = OFFSETS + 1764
VARIANTS = {"blendshapes": slice(LOOKS, None), "geometry": slice(0, OFFSETS),
            "geometry+scores": np.r_[0:OFFSETS, LOOKS:LOOKS + 52], "appearance": slice(0, LOOKS)}
# (stage 1, mapper kind) pairs compared; the first version was blendshapes/mlp
ROWS = (("blendshapes", "mlp"), ("geometry", "mlp"), ("geometry+scores", "mlp"),
        ("geometry", "solve"), ("geometry", "solve+mlp"), ("geometry+scores", "solve+mlp"),
        ("appearance", "solve"), ("appearance", "solve+mlp"))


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
    changes.setdefault("people", args.people)
    return DataOptions(regressor="appearance", regressor_config={"scores": True}, workers=args.workers,
                       progress=not args.quiet, mirror=args.mirror, **changes)


def identity_people(rig, args) -> PeopleSpec:
    """ict52's performers: the FaceKit identity model's modes cut to the rig's vertices, coefficients in +-3."""
    sys.path.insert(0, str(ROOT / "graphs" / "rigs" / "ict52"))
    import generate

    cache = Path(args.identities).with_suffix("").name + f"_on_{rig.name}.npz"
    path = Path(tempfile.gettempdir()) / cache
    if not path.exists():
        modes, neutral = generate.identity_modes(Path(args.identities).with_name("ict_facekit.npz"),
                                                 Path(args.identities))
        if neutral.shape != rig.geometry().neutral.shape or np.abs(neutral - rig.geometry().neutral).max() > 1e-3:
            sys.exit(f"benchmarks: {args.identities}: the FaceKit cut does not give {rig.name}'s vertices")
        np.savez(path, modes=modes)
    rng = np.random.default_rng(0x1D)
    count = len(np.load(path)["modes"])
    rows = tuple(tuple(float(c) for c in rng.uniform(-3, 3, count)) for _ in range(args.performers))
    return PeopleSpec(group=args.per_performer, modes=str(path), coefficients=rows)


def performer_sets(rig, args) -> tuple[DataSet, np.ndarray, dict]:
    """The performers' frontal samples, the person of each row, and who they are."""
    n = args.performers * args.per_performer
    options = data_options(args, samples=n, seed=2_000_003, augment=False, people=1.0,
                           people_stream=PERFORMER_STREAM, people_group=args.per_performer, max_active=3)
    if args.identities:
        people = identity_people(rig, args)
        data = make_dataset(rig, options, people)
        who = {"kind": "ICT FaceKit identity modes 3-9, coefficients U(-3, 3)",
               "coefficients": [list(r) for r in people.coefficients], "expressions": "1-3 active shapes"}
    else:
        data = make_dataset(rig, options)
        geometry = rig.geometry()
        spec = PeopleSpec(1.0, args.per_performer, PERFORMER_STREAM)
        who = {"kind": "varied people (rigs/people.py), performer stream",
               "moved": [spec.person(geometry, k).moved(geometry) for k in range(args.performers)]}
    return data, data.kept // args.per_performer, who


def file_scores(rig, path: str, data: DataSet, person: np.ndarray, count: int) -> dict:
    """A mapper file (its own stage-1 columns: geometry offsets or offsets + appearance) on the performers."""
    from facegraph.plugins.mappers.mapper_files import load_onnx_mapper

    mapper = load_onnx_mapper(path)
    columns = {"facegraph.geometry478": VARIANTS["geometry"], "facegraph.geometry478+appearance": VARIANTS["appearance"]}
    pred = np.clip(np.stack([mapper.run(row) for row in data.features[:, columns[mapper.regressor]]]), 0, 1)
    return {"regressor": mapper.regressor, **per_person(rig, pred, data, person, count)}


def calibrated_scores(rig, args, data: DataSet, person: np.ndarray) -> dict:
    """Each committed file calibrated to each performer from their simulated routine, against uncalibrated."""
    import onnx

    from facegraph.plugins.mappers import adapt, calibration
    from facegraph.plugins.mappers.mapper_files import mapper_from_model
    from facegraph.plugins.mappers.poses import poses_for
    from facegraph.plugins.training.dataset import build_features
    from facegraph.plugins.training.prompted import simulate
    from facegraph.plugins.training.trainer import stage1_info

    poses = poses_for(rig.shapes)
    routine = simulate(rig.geometry().deltas, poses, args.performers)
    spec = (replace(identity_people(rig, args), group=routine.group) if args.identities
            else PeopleSpec(1.0, routine.group, PERFORMER_STREAM))
    read = build_features(rig, routine.weights, stage1_info(data_options(args)), workers=args.workers,
                          views=routine.views, mirror=args.mirror, people=spec)
    out = {"poses": [p.name for p in poses], "holds": f"{len(routine.views)} renders ({routine.group} per performer)",
           "no_face": read.dropped, "intensity": np.round(routine.intensity, 2).tolist()}
    columns = {"facegraph.geometry478": VARIANTS["geometry"], "facegraph.geometry478+appearance": VARIANTS["appearance"]}
    for path in args.committed:
        model, _ = calibration.read_model(path)
        meta = {p.key: p.value for p in model.metadata_props}
        cols = columns[meta["regressor"]]
        solve = calibration.trained_solve(model, path)
        rows = {"mae": [], "mae_active": [], "uncalibrated_mae_active": [], "fit_s": [], "poses_used": []}
        for k in range(args.performers):
            neutral, held = routine.readings(read.features[:, cols], read.found, k)
            started = time.monotonic()
            adaptation = adapt.fit_performer(solve, neutral, held)
            constants = adapt.calibrated_constants(solve, adaptation)
            rows["fit_s"].append(round(time.monotonic() - started, 3))
            copy = onnx.ModelProto()
            copy.CopyFrom(model)
            rows["poses_used"].append(len(held))
            for label, mapper in (("", mapper_from_model(copy, path, "auto", constants)),
                                  ("uncalibrated_", mapper_from_model(model, path))):
                own = data.features[person == k][:, cols]
                pred = np.clip(np.stack([mapper.run(r) for r in own]), 0, 1)
                report = error_report(pred, data.weights[person == k], rig.names, rig.threshold)
                for key in (("mae", "mae_active") if not label else ("mae_active",)):
                    rows[label + key].append(report[key])
        out[f"file:{path}"] = rows
    return out


def renamed(rig, features: np.ndarray) -> np.ndarray:
    """`mapper.rename` of the 52 scores (the last columns) onto the rig's ARKit names; a shape without one gets 0."""
    scores = np.hstack([features[:, LOOKS:], np.zeros((len(features), 1), np.float32)])
    index = [SCORE_NAMES.index(shape.arkit[0]) if shape.arkit else -1 for shape in rig.shapes]
    return np.clip(scores[:, index], 0, 1)


def per_person(rig, pred: np.ndarray, data: DataSet, person: np.ndarray, count: int,
               keys=("mae", "mae_active")) -> dict:
    reports = [error_report(pred[person == k], data.weights[person == k], rig.names, rig.threshold)
               for k in range(count)]
    return {key: [r[key] for r in reports] for key in keys}


def performer_scores(rig, models: dict, data: DataSet, person: np.ndarray, count: int) -> dict:
    out = {}
    for name, model in models.items():
        pred = np.clip(model.predict(data.features[:, VARIANTS[name.split("/")[0]]]), 0, 1)
        out[name] = per_person(rig, pred, data, person, count, ("mae", "mae_active", "mae_inactive"))
    if any(shape.arkit for shape in rig.shapes):
        out["rename_baseline"] = per_person(rig, renamed(rig, data.features), data, person, count)
    return out


def compare(rig, data: DataSet, options: TrainOptions, rows=ROWS) -> tuple[dict, dict]:
    results, models = {}, {}
    for stage1, kind in rows:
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
    parser.add_argument("--people", type=float, default=1.0,
                        help="training renders on varied people of this strength, as rig train (0: the rig's face)")
    parser.add_argument("--performers", type=int, default=0, help="also score the mappers on this many other people")
    parser.add_argument("--per-performer", type=int, default=300, help="frontal expressions per performer")
    parser.add_argument("--calibrate", action="store_true",
                        help="with --performers and --committed: each performer goes through the calibration "
                             "routine's prompted poses (imperfectly, training/prompted.py) and the files are scored "
                             "calibrated to them against uncalibrated")
    parser.add_argument("--committed", nargs="*", default=[], metavar="MAPPER.onnx",
                        help="also score these mapper files (e.g. the committed one) on the performers")
    parser.add_argument("--identities", help="ict_identities.npz: performers of the ICT FaceKit (ict52)")
    parser.add_argument("--skip", nargs="*", default=[], choices=("dense", "turned_head"),
                        help="sections to leave out")
    parser.add_argument("--rows", nargs="*", default=None, metavar="STAGE1/KIND",
                        help="train only these rows (e.g. appearance/solve+mlp; none: score only --committed files)")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args()
    rig = load_rig(args.rig)
    options = TrainOptions(progress=False)
    out: dict = {"rig": rig.name, "mirror": args.mirror,
                 "machine": {"cpus": os.cpu_count(), "load_average_start": os.getloadavg()}}

    models: dict = {}
    if args.data or args.samples:
        if args.data:
            sparse = load_saved(args.data, args.mirror)
        else:
            sparse = make_dataset(rig, data_options(args, samples=args.samples, augment=True))
            if args.save_data:
                sparse.save(args.save_data)
        rows = ROWS if args.rows is None else [r for r in ROWS if "/".join(r) in args.rows]
        out["sparse"], models = compare(rig, sparse, options, rows)
        out["sparse"]["samples"] = {"used": len(sparse.weights), "no_face": sparse.dropped,
                                    "render_stage1_per_s": sparse.seconds.get("samples_per_s")}
    else:   # --samples 0: the committed files only (e.g. --performers N --calibrate --committed FILE)
        args.skip = ["dense", "turned_head"]

    if args.frontal_samples or args.frontal_data:
        if args.frontal_data:
            front = load_saved(args.frontal_data, args.mirror)
        else:
            front = make_dataset(rig, data_options(args, samples=args.frontal_samples, augment=False, seed=5))
            if args.save_frontal_data:
                front.save(args.save_frontal_data)
        out["sparse_frontal"], _ = compare(rig, front, options)
        out["sparse_frontal"]["samples"] = {"used": len(front.weights), "no_face": front.dropped}

    if models and any(shape.arkit for shape in rig.shapes):   # a shape without an ARKit name gets 0
        _, _, test = split(len(sparse.weights), options.val_fraction, options.test_fraction, options.seed)
        out["rename_baseline"] = summary(error_report(renamed(rig, sparse.features[test]), sparse.weights[test],
                                                      rig.names, rig.threshold))

    if args.performers:
        perf, person, who = performer_sets(rig, args)
        out["performers"] = {"who": who, "per_performer": args.per_performer, "used": len(perf.weights),
                             **performer_scores(rig, models, perf, person, args.performers)}
        for path in args.committed:
            out["performers"][f"file:{path}"] = file_scores(rig, path, perf, person, args.performers)
        if args.calibrate:
            out["performers"]["calibrated"] = calibrated_scores(rig, args, perf, person)

    if args.dense_samples and "dense" not in args.skip:
        drawn = int(round(args.dense_samples / (1 - options.val_fraction - options.test_fraction)))
        dense = make_dataset(rig, data_options(args, samples=drawn, sampling="dense", seed=11))
        out["dense"], _ = compare(rig, dense, options)
        out["dense"]["samples"] = {"drawn": drawn, "train": args.dense_samples, "no_face": dense.dropped,
                                   "paper": {"mae": 0.07, "trivial": 0.25}}

    if args.eval_samples and "turned_head" not in args.skip:
        fresh = dict(samples=args.eval_samples, seed=1_000_003, people_stream=PERFORMER_STREAM)   # unseen faces
        frontal = make_dataset(rig, data_options(args, **fresh))
        turned = make_dataset(rig, data_options(args, **fresh, view=View(yaw=15)))
        generic = make_dataset(rig, data_options(args, **fresh, neutral="generic"))
        out["turned_head"] = {name: {"frontal": score(models[name], frontal, name, rig),
                                     "yaw_15": score(models[name], turned, name, rig),
                                     "frontal_generic_neutral": score(models[name], generic, name, rig)}
                              for name in ("appearance/solve+mlp", "appearance/solve", "geometry/solve+mlp",
                                           "geometry/solve", "geometry/mlp", "blendshapes/mlp") if name in models}
    out["machine"]["load_average_end"] = os.getloadavg()
    json.dump(out, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
