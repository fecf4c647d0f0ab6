"""`facegraph batch` throughput: local pool (1 and 2 workers), Ray (2 workers), MediaPipe VIDEO mode; prints JSON.

    benchmarks/setup_reference.sh              # once: MediaPipe in its own venv (or FACEGRAPH_MP_VENV=...)
    .venv/bin/python benchmarks/batch.py       # [--clips 8] [--frames 90] [--repeats 2]

Every side reads the same MJPG clips (the sample portrait panning, turning, zooming;
benchmarks/frames.py) and tracks one face with blendshapes. Ours: graphs/video_to_csv.yaml
(face mesh with one inference thread) writing a Live Link Face CSV per clip, through the
`facegraph batch` command, so process start-up, graph building and model loading are in
the time, as a user sees it. Ray: a one-node cluster of 2 CPUs started first (`ray start
--head`, not timed: a cluster outlives a batch), then `--engine ray --address`. MediaPipe:
its FaceLandmarker in VIDEO mode over the same clips, decoding with OpenCV (its creation
not timed). "per core" runs are pinned to CPU 0, and CPU seconds (ours: the CLI and its pool;
MediaPipe: its process) give frames per CPU second, which other load on a shared machine does
not inflate. The best of --repeats runs of each is kept, with every run's seconds (the first
is cold: fresh processes, on Ray fresh workers; later Ray runs reuse the cluster's workers).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))
from _reference import reference_python  # noqa: E402
from frames import sequence  # noqa: E402

GRAPH = REPO / "graphs" / "video_to_csv.yaml"
KINDS = ("pan", "turn", "zoom", "mixed")


def make_clips(folder: Path, count: int, frames: int) -> list[Path]:
    clips = []
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(count):
        path = folder / f"clip{k:02d}.avi"
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (640, 480))
        for frame in sequence(KINDS[k % len(KINDS)], frames):
            writer.write(frame)
        writer.release()
        clips.append(path)
    return clips


def batch(clips: list[Path], out: Path, *extra: str, cpus: int | None = None) -> dict:
    """One `facegraph batch` run; wall seconds, frames and frames/s from its report."""
    exe = Path(sys.executable).with_name("facegraph")
    command = [str(exe), "batch", str(GRAPH), "--inputs", str(clips[0].parent / "*.avi"), "--out", str(out),
               "--set", "mesh.threads=1", "--set", "take.timecode=zero", "--quiet", *extra]
    pin = (lambda: os.sched_setaffinity(0, set(range(cpus)))) if cpus else None
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, cwd=REPO, preexec_fn=pin)
    seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)   # the CLI and its pool (Ray's workers are not ours)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    if done.returncode != 0:
        sys.exit(f"benchmarks: {' '.join(command)} failed:\n{done.stderr[-2000:]}")
    report = json.loads((out / "batch-report.json").read_text())
    result = {"seconds": round(seconds, 3), "frames": report["frames"], "frames_per_s": round(report["frames"] / seconds, 1)}
    if "--engine" not in extra:
        result |= {"cpu_seconds": round(cpu, 3), "frames_per_cpu_s": round(report["frames"] / cpu, 1)}
    return result


def best(runs: list[dict]) -> dict:
    """The fastest run, with every run's seconds; the first is cold (fresh processes; on Ray fresh workers)."""
    return {**min(runs, key=lambda r: r["seconds"]), "runs_seconds": [r["seconds"] for r in runs]}


def start_ray(temp: Path, cpus: int) -> tuple[subprocess.Popen, str]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ray_exe = str(Path(sys.executable).with_name("ray"))
    head = subprocess.Popen([ray_exe, "start", "--head", "--block", f"--port={port}", "--node-ip-address=127.0.0.1",
                             f"--num-cpus={cpus}", "--object-store-memory=200000000", "--include-dashboard=false",
                             "--disable-usage-stats", f"--temp-dir={temp}"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True,
                            env=dict(os.environ, RAY_USAGE_STATS_ENABLED="0"))
    address = f"127.0.0.1:{port}"
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            time.sleep(0.3)
    # the raylet registers its CPUs after the GCS port opens: wait for them through a driver
    code = ("import ray, sys, time, logging; ray.init(address=sys.argv[1], logging_level=logging.ERROR)\n"
            "while ray.cluster_resources().get('CPU', 0) < int(sys.argv[2]): time.sleep(0.2)")
    try:
        subprocess.run([sys.executable, "-c", code, address, str(cpus)], check=True, timeout=90, capture_output=True)
    except (subprocess.SubprocessError, OSError):
        stop_ray(head)
        sys.exit("benchmarks: the Ray head did not start")
    return head, address


def stop_ray(head: subprocess.Popen, address: str = "") -> None:
    """SIGINT stops `ray start --block` and what it started; its session's group is killed if it does not."""
    os.killpg(head.pid, signal.SIGINT)
    try:
        head.wait(timeout=30)
    except subprocess.TimeoutExpired:
        pass
    try:
        os.killpg(head.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    head.wait()
    record = Path(tempfile.gettempdir()) / "ray" / "ray_current_cluster"   # `--address auto` must not find it
    if address and record.is_file() and record.read_text().strip().endswith(":" + address.rsplit(":", 1)[1]):
        record.unlink()


def mediapipe(clips: list[Path], cpus: int | None) -> dict:
    from facegraph.engine import models
    from facegraph.plugins.face.mediapipe.bundle import MODEL_NAME

    command = [reference_python(), str(HERE / "mp_batch_worker.py"), str(models.ensure(MODEL_NAME))]
    command += ["--cpus", str(cpus)] if cpus else []
    done = subprocess.run(command + [str(c) for c in clips], capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"benchmarks: MediaPipe worker failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", type=int, default=8)
    parser.add_argument("--frames", type=int, default=90)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    load_start = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="fgbb-") as tmp:
        tmp = Path(tmp)
        clips = make_clips(tmp / "clips", args.clips, args.frames)
        runs: dict[str, list[dict]] = {"local_1_worker_per_core": [], "local_2_workers": [], "ray_2_workers": []}
        head, address = start_ray(tmp / "ray", 2)
        try:
            for r in range(args.repeats):   # interleaved, so a burst of load elsewhere hits every side alike
                runs["local_1_worker_per_core"].append(batch(clips, tmp / f"l1-{r}", "--workers", "1", cpus=1))
                runs["local_2_workers"].append(batch(clips, tmp / f"l2-{r}", "--workers", "2"))
                runs["ray_2_workers"].append(batch(clips, tmp / f"r2-{r}", "--engine", "ray", "--address", address,
                                                   "--workers", "2"))
        finally:
            stop_ray(head, address)
        results = {name: best(r) for name, r in runs.items()}
        results["mediapipe_video_per_core"] = mediapipe(clips, 1)
        results["mediapipe_video_all_cores"] = mediapipe(clips, None)
    local, ray = results["local_2_workers"]["seconds"], results["ray_2_workers"]["seconds"]
    local_cold = results["local_2_workers"]["runs_seconds"][0]
    ray_cold = results["ray_2_workers"]["runs_seconds"][0]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=REPO).stdout.strip()
    print(json.dumps({
        "clips": args.clips, "frames_per_clip": args.frames, "size": "640x480", "repeats": args.repeats,
        "commit": commit, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "cpus": os.cpu_count(),
        "load_average_start": [round(v, 2) for v in load_start],
        "load_average_end": [round(v, 2) for v in os.getloadavg()],
        "results": results,
        "ray_overhead_vs_local_2_workers_percent": round(100 * (ray - local) / local, 1),
        "ray_overhead_first_runs_percent": round(100 * (ray_cold - local_cold) / local_cold, 1),
        "mediapipe_frames_per_cpu_s": round(results["mediapipe_video_per_core"]["frames"]
                                            / results["mediapipe_video_per_core"]["cpu_seconds"], 1),
    }, indent=1))


if __name__ == "__main__":
    main()
