"""Per-frame tracking latency and peak memory: facegraph vs MediaPipe FaceLandmarker (VIDEO mode); prints JSON.

    benchmarks/setup_reference.sh             # once: MediaPipe in its own venv (or FACEGRAPH_MP_VENV=...)
    .venv/bin/python benchmarks/tracking.py   # [--frames 300] [--repeats 2] [--compare auto,litert]

Both sides get the same 640x480 BGR frame sequence (the sample portrait panning, turning,
zooming and changing brightness; benchmarks/frames.py), produce the same outputs (478
landmarks, 52 blendshapes, the facial transformation matrix) and track (the detector runs
only when no face is tracked). Each side runs in its own process, reading frames one at a
time from a raw file, so peak RSS is the pipeline's own. Latency = the per-frame call
(ours: FaceLandmarker.process; MediaPipe: detect_for_video, its BGR -> RGB copy made before
the clock); the first 5 frames are warm-up on both sides. Also reported: the process CPU time
per frame (all threads), which other jobs on a shared machine do not inflate. Two settings: `single_core`
(both processes pinned to one CPU; ours with 1 inference thread; MediaPipe has no thread
option) and `default` (all cores; ours with one inference thread per core, MediaPipe as it
comes). With --graph, the whole track_video.yaml graph is also timed through the CLI.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _reference import (MP_WORKER, peak_rss_mb, read_raw_frames, reference_python, run_worker,  # noqa: E402
                        summary_ms, write_raw_frames)

from facegraph.plugins.face.mediapipe import bundle  # noqa: E402
from facegraph.plugins.face.mediapipe.mirror_pairs import usable_cores  # noqa: E402

WARMUP = 5


def worker(spec_path: str, threads: int, cpus: int | None, backend: str, mirror: bool = False) -> dict:
    """Our side, in a fresh process: latency of every frame and peak RSS."""
    if cpus:
        os.sched_setaffinity(0, set(range(cpus)))
    from facegraph.plugins.face.mediapipe.pipeline import FaceLandmarker

    spec = json.load(open(spec_path))
    # --mirror: as landmarks.facemesh mirror: true, the flipped reading beside the other when there is a core for it
    model = FaceLandmarker(threads=threads, tracking=True, backend=backend, mirror=mirror,
                           mirror_beside=mirror and usable_cores() > 1)
    latencies, cpu, faces = [], [], 0
    for i, frame in enumerate(read_raw_frames(spec)):
        start, start_cpu = time.perf_counter(), time.process_time()
        result = model.process(frame, i * 0.033)
        latencies.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
        faces += bool(result)
    return {"latencies": latencies, "cpu": cpu, "faces": faces, "detector_calls": model.tracker.detector_calls,
            "peak_rss_mb": peak_rss_mb(), "landmark_backend": bundle.backend_for(bundle.LANDMARKS, backend)}


def side(result: dict) -> dict:
    cpu = summary_ms(result["cpu"][WARMUP:])
    return {**summary_ms(result["latencies"][WARMUP:]), "cpu_ms_median": cpu["median"], "cpu_ms_p95": cpu["p95"],
            "faces": result["faces"],
            "peak_rss_mb": round(result["peak_rss_mb"], 1),
            **({"detector_calls": result["detector_calls"]} if "detector_calls" in result else {}),
            **({"landmark_backend": result["landmark_backend"]} if "landmark_backend" in result else {})}


def graph_run(frames: list[np.ndarray], tmp: Path) -> dict:
    """The shipped graph end to end through the CLI (source.video -> ... -> sink.jsonl)."""
    import cv2

    clip = tmp / "clip.avi"
    writer = cv2.VideoWriter(str(clip), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (640, 480))
    for frame in frames:
        writer.write(frame)
    writer.release()
    stats = tmp / "stats.json"
    exe = Path(sys.executable).with_name("facegraph")
    started = time.perf_counter()
    done = subprocess.run([str(exe), "run", str(HERE.parent / "graphs" / "track_video.yaml"), "--set", f"src.path={clip}",
                           "--set", f"out.path={tmp / 'out.jsonl'}", "--stats-json", str(stats)],
                          capture_output=True, text=True, cwd=HERE.parent)
    wall = time.perf_counter() - started
    if done.returncode != 0:
        return {"error": done.stderr.strip().splitlines()[-1:]}
    data = json.loads(stats.read_text())
    lines = (tmp / "out.jsonl").read_text().count("\n")
    nodes = {k: v.get("latency_ms") for k, v in data["nodes"].items() if k in ("mesh", "expr")}
    return {"frames_out": lines, "wall_s_including_start": round(wall, 2),
            "graph_fps": round(lines / data["seconds"], 1) if data.get("seconds") else None,
            "node_latency_ms": nodes}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=2, help="runs per side and setting (alternating); best median kept")
    parser.add_argument("--graph", action="store_true", help="also time graphs/track_video.yaml through the CLI")
    parser.add_argument("--worker", metavar="SPEC", help=argparse.SUPPRESS)
    parser.add_argument("--backend", default="auto", choices=bundle.BACKENDS,
                        help="our inference runtime (auto: OpenVINO for the landmark model when installed)")
    parser.add_argument("--compare", default="", metavar="B1,B2",
                        help="time several of our backends in the same runs, e.g. auto,litert (first = 'ours')")
    parser.add_argument("--mirror", action="store_true",
                        help="our side with the face mesh's mirror averaging (landmarks.facemesh mirror: true)")
    parser.add_argument("--threads", type=int, default=1, help=argparse.SUPPRESS)
    parser.add_argument("--cpus", type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker(args.worker, args.threads, args.cpus or None, args.backend, args.mirror)))
        return

    args.compare = [b.strip() for b in (args.compare or args.backend).split(",") if b.strip()]
    if any(b not in bundle.BACKENDS for b in args.compare):
        parser.error(f"--compare: expected backends among auto, litert, openvino, found {args.compare}")

    import frames as inputs
    from facegraph.engine import models
    from facegraph.plugins.face.mediapipe.bundle import MODEL_NAME

    task = str(models.ensure(MODEL_NAME))
    mp_python = reference_python()
    sequence = list(inputs.sequence("mixed", args.frames, (640, 480)))
    out: dict = {"benchmark": "tracking", "mirror": args.mirror, "frames": len(sequence), "size": [640, 480], "warmup_frames": WARMUP,
                 "cpu_count": os.cpu_count(),
                 "load_average_at_start": [round(x, 2) for x in os.getloadavg()]}  # other work skews timings
    with tempfile.TemporaryDirectory(prefix="facegraph-tracking-") as tmp:
        spec = Path(tmp) / "frames.json"
        spec.write_text(json.dumps(write_raw_frames(Path(tmp) / "frames.u8", sequence)))
        for setting, cpus, threads in (("single_core", 1, 1), ("default", 0, 0)):
            ours_runs: dict[str, list] = {b: [] for b in args.compare}
            mp_runs = []
            for _ in range(args.repeats):
                cpu_args = ["--cpus", str(cpus)] if cpus else []
                for backend in args.compare:
                    ours_runs[backend].append(run_worker([sys.executable, __file__, "--worker", str(spec), "--backend",
                                                          backend, "--threads", str(threads), *cpu_args,
                                                          *(["--mirror"] if args.mirror else [])]))
                mp_runs.append(run_worker([mp_python, str(MP_WORKER), "timing", task, str(spec), *cpu_args]))
            theirs = min((side(r) for r in mp_runs), key=lambda s: s["median"])
            theirs["mediapipe"] = mp_runs[0]["mediapipe"]
            rows = {}
            for backend, runs in ours_runs.items():
                ours = min((side(r) for r in runs), key=lambda s: s["median"])
                rows[backend] = {"ours": {**ours, "inference_threads": threads or os.cpu_count()},
                                 "ratio_median": round(ours["median"] / theirs["median"], 3),
                                 "ratio_p95": round(ours["p95"] / theirs["p95"], 3),
                                 "ratio_cpu_median": round(ours["cpu_ms_median"] / theirs["cpu_ms_median"], 3),
                                 "runs_medians_ours": [side(r)["median"] for r in runs]}
            first = rows.pop(args.compare[0])
            out[setting] = {**first, "mediapipe_video_mode": theirs,
                            "runs_medians_mediapipe": [side(r)["median"] for r in mp_runs],
                            **({"other_backends": rows} if rows else {})}
        if args.graph:
            out["graph_track_video"] = graph_run(sequence, Path(tmp))
    out["load_average_at_end"] = [round(x, 2) for x in os.getloadavg()]
    out["goal"] = "ratio_median <= 0.8"
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
