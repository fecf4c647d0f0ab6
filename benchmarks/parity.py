"""Parity of facegraph's face pipeline with Google's MediaPipe FaceLandmarker on the same pixels; prints JSON.

    benchmarks/setup_reference.sh            # once: MediaPipe in its own venv (or FACEGRAPH_MP_VENV=...)
    .venv/bin/python benchmarks/parity.py    # [--frames 60]

Inputs (benchmarks/frames.py): the public-domain sample portrait and transformed copies
(scale 0.3x-2x, rotation to 30 degrees, translation, brightness/contrast, JPEG q20 and q8,
mirror) in IMAGE mode, and four 640x480 clips made from it (pan, turn, zoom, mixed) in
VIDEO mode (tracking on both sides; MediaPipe also smooths landmarks, we do not).
Metrics per input: landmark error = mean distance over the 478 points in % of the
inter-ocular distance (iris centres 468-473 of MediaPipe's result), blendshape MAE over
the 52 scores, max |difference| of the 4x4 facial transformation matrix, and whether both
found a face. Targets: landmarks <= 1 % IOD, blendshapes MAE <= 0.01.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import frames as inputs  # noqa: E402
from _reference import MP_WORKER, reference_python, run_worker  # noqa: E402

from facegraph.engine import models  # noqa: E402
from facegraph.plugins.face.mediapipe.bundle import MODEL_NAME  # noqa: E402
from facegraph.plugins.face.mediapipe import bundle  # noqa: E402
from facegraph.plugins.face.mediapipe.pipeline import FaceLandmarker  # noqa: E402


def ours(frames: np.ndarray, video: bool, threads: int, backend: str):
    model = FaceLandmarker(threads=threads, tracking=video, backend=backend)
    rows = []
    for i, frame in enumerate(frames if video else frames[None]):
        result = model.process(frame, i * 0.033 if video else None)   # MediaPipe gets i * 33 ms
        if result:
            rows.append((result[0].landmarks, result[0].blendshapes, result[0].matrix))
        else:
            rows.append((np.full((478, 3), np.nan), np.full(52, np.nan), np.full((4, 4), np.nan)))
    return [np.stack([r[j] for r in rows]) for j in range(3)]


def compare(mine, ref, width: int, height: int) -> dict:
    (lm, bs, mat), (rlm, rbs, rmat) = mine, ref
    have, ref_have = ~np.isnan(lm[:, 0, 0]), ~np.isnan(rlm[:, 0, 0])
    both = have & ref_have
    row = {"frames": int(len(lm)), "face_agreement": float((have == ref_have).mean()),
           "faces_ours": int(have.sum()), "faces_mediapipe": int(ref_have.sum())}
    if both.any():
        px = np.array([width, height])
        dist = np.linalg.norm((lm[both, :, :2] - rlm[both, :, :2]) * px, axis=2)           # (k, 478)
        iod = np.linalg.norm((rlm[both, 468, :2] - rlm[both, 473, :2]) * px, axis=1)      # (k,)
        per_frame = dist.mean(1) / iod * 100
        row.update(landmark_err_pct_iod=round(float(per_frame.mean()), 4),
                   landmark_err_pct_iod_worst_frame=round(float(per_frame.max()), 4),
                   blendshape_mae=round(float(np.abs(bs[both] - rbs[both]).mean()), 5),
                   blendshape_max_abs=round(float(np.abs(bs[both] - rbs[both]).max()), 4),
                   matrix_rot_max_abs=round(float(np.abs(mat[both, :3, :3] - rmat[both, :3, :3]).max()), 5),
                   matrix_trans_max_abs_cm=round(float(np.abs(mat[both, :3, 3] - rmat[both, :3, 3]).max()), 4))
    return row


def summary(rows: dict) -> dict:
    scored = [r for r in rows.values() if "landmark_err_pct_iod" in r]
    return {"inputs": len(rows), "inputs_compared": len(scored),
            "face_agreement_all": all(r["face_agreement"] == 1.0 for r in rows.values()),
            "landmark_err_pct_iod_mean": round(float(np.mean([r["landmark_err_pct_iod"] for r in scored])), 4),
            "landmark_err_pct_iod_worst": max(r["landmark_err_pct_iod_worst_frame"] for r in scored),
            "blendshape_mae_mean": round(float(np.mean([r["blendshape_mae"] for r in scored])), 5),
            "blendshape_mae_worst": max(r["blendshape_mae"] for r in scored)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60, help="frames per video sequence")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--backend", default="auto", choices=bundle.BACKENDS,
                        help="our inference runtime (auto: OpenVINO for the landmark model when installed)")
    args = parser.parse_args()
    task = str(models.ensure(MODEL_NAME))
    stills = inputs.stills()
    clips = {f"video_{k}": inputs.sequence(k, args.frames) for k in ("pan", "turn", "zoom", "mixed")}
    with tempfile.TemporaryDirectory(prefix="facegraph-parity-") as tmp:
        source, target = Path(tmp) / "in.npz", Path(tmp) / "out.npz"
        np.savez(source, **stills, **clips)
        started = time.perf_counter()
        info = run_worker([reference_python(), str(MP_WORKER), "outputs", task, str(source), str(target)])
        reference_s = time.perf_counter() - started
        ref = dict(np.load(target))
    rows_image, rows_video = {}, {}
    for group, items, video in ((rows_image, stills, False), (rows_video, clips, True)):
        for name, frames in items.items():
            h, w = frames.shape[-3:-1]
            mine = ours(frames, video, args.threads, args.backend)
            group[name] = compare(mine, [ref[f"{name}|{k}"] for k in ("landmarks", "blendshapes", "matrix")], w, h)
    total = summary({**rows_image, **rows_video})
    print(json.dumps({
        "benchmark": "parity", "reference": f"mediapipe {info['mediapipe']} FaceLandmarker",
        "model": f"{MODEL_NAME} ({task})",
        "backends": {name: bundle.backend_for(name, args.backend) for name in (bundle.DETECTOR, bundle.LANDMARKS, bundle.BLENDSHAPES)},
        "targets": {"landmark_err_pct_iod": 1.0, "blendshape_mae": 0.01},
        "image_mode": {"summary": summary(rows_image), "inputs": rows_image},
        "video_mode": {"summary": summary(rows_video), "inputs": rows_video},
        "all": total,
        # strict: every single input within both targets; mean: the averages over all inputs
        "pass_every_input": total["landmark_err_pct_iod_worst"] <= 1.0 and total["blendshape_mae_worst"] <= 0.01
                            and total["face_agreement_all"],
        "pass_mean": total["landmark_err_pct_iod_mean"] <= 1.0 and total["blendshape_mae_mean"] <= 0.01
                     and total["face_agreement_all"],
        "reference_run_s": round(reference_s, 1),
    }, indent=2))


if __name__ == "__main__":
    main()
