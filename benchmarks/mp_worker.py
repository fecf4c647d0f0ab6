"""Runs Google's MediaPipe FaceLandmarker (the reference) in its own venv; called by parity.py / tracking.py.

    python mp_worker.py outputs TASK IN.npz OUT.npz      # each key: HxWx3 BGR image (IMAGE mode)
                                                         # or NxHxWx3 sequence (VIDEO mode, fresh tracker)
    python mp_worker.py timing TASK RAW.json [--cpus 1] [--pace FPS]
                                                         # VIDEO mode latency per frame + peak RSS, JSON;
                                                         # --pace: one frame every 1/FPS s, as a camera gives them

Frames arrive in OpenCV's BGR order; the BGR -> RGB copy MediaPipe needs is made before the
clock starts. Only numpy, mediapipe, the standard library and _reference.py (numpy + stdlib) are used here.
"""

from __future__ import annotations

import json
import os
import sys
import time

import numpy as np
import mediapipe as mp
from _reference import peak_rss_mb  # this folder is on sys.path: the worker runs as a script
from mediapipe.tasks.python import BaseOptions, vision


def landmarker(task: str, video: bool):
    options = vision.FaceLandmarkerOptions(
        base_options=BaseOptions(model_asset_path=task),
        running_mode=vision.RunningMode.VIDEO if video else vision.RunningMode.IMAGE,
        num_faces=1, output_face_blendshapes=True, output_facial_transformation_matrixes=True)
    return vision.FaceLandmarker.create_from_options(options)


def to_image(bgr: np.ndarray):
    return mp.Image(image_format=mp.ImageFormat.SRGB, data=np.ascontiguousarray(bgr[:, :, ::-1]))


def unpack(result):
    lm = np.full((478, 3), np.nan)
    bs = np.full(52, np.nan)
    mat = np.full((4, 4), np.nan)
    if result.face_landmarks:
        lm = np.array([[p.x, p.y, p.z] for p in result.face_landmarks[0]])
        bs = np.array([c.score for c in result.face_blendshapes[0]])
        mat = np.array(result.facial_transformation_matrixes[0])
    return lm, bs, mat


def outputs(task: str, source: str, target: str) -> dict:
    data = dict(np.load(source))
    out = {}
    for key, frames in data.items():
        video = frames.ndim == 4
        seq = frames if video else frames[None]
        with landmarker(task, video) as model:
            rows = [unpack(model.detect_for_video(to_image(f), i * 33) if video else model.detect(to_image(f)))
                    for i, f in enumerate(seq)]
        for j, name in enumerate(("landmarks", "blendshapes", "matrix")):
            out[f"{key}|{name}"] = np.stack([r[j] for r in rows])
    np.savez(target, **out)
    return {"items": len(data), "mediapipe": mp.__version__}


def timing(task: str, spec_path: str, cpus: int | None, pace: float = 0.0) -> dict:
    if cpus:
        os.sched_setaffinity(0, set(range(cpus)))
    spec = json.load(open(spec_path))
    h, w = spec["height"], spec["width"]
    buffer = np.empty((h, w, 3), np.uint8)
    latencies, cpu, faces = [], [], 0
    step = 1.0 / pace if pace else 0.0
    with landmarker(task, True) as model, open(spec["path"], "rb") as file:
        due = time.perf_counter()
        for i in range(spec["count"]):
            if step:   # a camera's pace: the frame arrives, then the call; idle until the next one
                due += step
                time.sleep(max(0.0, due - time.perf_counter()))
            file.readinto(memoryview(buffer).cast("B"))
            image = to_image(buffer)
            start, start_cpu = time.perf_counter(), time.process_time()
            result = model.detect_for_video(image, i * 33)
            latencies.append(time.perf_counter() - start)
            cpu.append(time.process_time() - start_cpu)
            faces += bool(result.face_landmarks)
    return {"latencies": latencies, "cpu": cpu, "faces": faces,
            "peak_rss_mb": peak_rss_mb(), "mediapipe": mp.__version__}


if __name__ == "__main__":
    action, task = sys.argv[1], sys.argv[2]
    if action == "outputs":
        print(json.dumps(outputs(task, sys.argv[3], sys.argv[4])))
    else:
        cpus = int(sys.argv[sys.argv.index("--cpus") + 1]) if "--cpus" in sys.argv else None
        pace = float(sys.argv[sys.argv.index("--pace") + 1]) if "--pace" in sys.argv else 0.0
        print(json.dumps(timing(task, sys.argv[3], cpus, pace)))
