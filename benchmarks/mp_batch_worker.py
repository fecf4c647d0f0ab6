"""MediaPipe's own FaceLandmarker in VIDEO mode over video files, the reference of benchmarks/batch.py; prints JSON.

    python mp_batch_worker.py TASK [--cpus 1] CLIP...

Runs in the MediaPipe venv (benchmarks/setup_reference.sh). Each clip gets a fresh VIDEO-mode
landmarker (as each batch input gets a fresh graph) and is decoded with OpenCV, as source.video
does; the clock covers decoding and detect_for_video, the landmarker's creation excluded.
"""

from __future__ import annotations

import json
import os
import sys
import time

import cv2
import numpy as np
import mediapipe as mp
from mediapipe.tasks.python import BaseOptions, vision


def main() -> None:
    args = sys.argv[1:]
    task = args.pop(0)
    if args[0] == "--cpus":
        os.sched_setaffinity(0, set(range(int(args[1]))))
        args = args[2:]
    frames = faces = 0
    seconds = 0.0
    cpu_start = time.process_time()
    for clip in args:
        options = vision.FaceLandmarkerOptions(base_options=BaseOptions(model_asset_path=task),
                                               running_mode=vision.RunningMode.VIDEO, num_faces=1,
                                               output_face_blendshapes=True)
        with vision.FaceLandmarker.create_from_options(options) as model:
            cap = cv2.VideoCapture(clip)
            start = time.perf_counter()
            index = 0
            while True:
                ok, bgr = cap.read()
                if not ok:
                    break
                image = mp.Image(image_format=mp.ImageFormat.SRGB, data=np.ascontiguousarray(bgr[:, :, ::-1]))
                faces += bool(model.detect_for_video(image, index * 33).face_landmarks)
                index += 1
            seconds += time.perf_counter() - start
            cap.release()
            frames += index
    print(json.dumps({"frames": frames, "faces": faces, "seconds": round(seconds, 3),
                      "frames_per_s": round(frames / seconds, 1), "cpu_seconds": round(time.process_time() - cpu_start, 3),
                      "mediapipe": mp.__version__}))


if __name__ == "__main__":
    main()
