"""Shared plumbing of the benchmarks: the MediaPipe reference venv, worker subprocesses, frame files, and the
python-osc reference of OSC framing."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
MP_WORKER = HERE / "mp_worker.py"


def reference_python() -> str:
    """The MediaPipe venv's python: $FACEGRAPH_MP_VENV, else benchmarks/.mpvenv (setup_reference.sh makes it)."""
    venv = Path(os.environ.get("FACEGRAPH_MP_VENV") or HERE / ".mpvenv")
    python = venv / "bin" / "python"
    if not python.exists():
        sys.exit(f"benchmarks: no MediaPipe reference environment at {venv}; run benchmarks/setup_reference.sh "
                 "(or set FACEGRAPH_MP_VENV to an existing venv with mediapipe)")
    return str(python)


def run_worker(command: list[str]) -> dict:
    """Run a worker subprocess that prints one JSON object on its last stdout line."""
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"benchmarks: worker failed: {' '.join(command)}\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def write_raw_frames(path: Path, frames: list[np.ndarray]) -> dict:
    """Frames of one shape as raw uint8 (read back one at a time, so RSS holds one frame)."""
    with open(path, "wb") as file:
        for frame in frames:
            file.write(np.ascontiguousarray(frame, np.uint8).tobytes())
    h, w = frames[0].shape[:2]
    return {"path": str(path), "count": len(frames), "height": h, "width": w}


def read_raw_frames(spec: dict):
    """Yield the frames of a raw file, reusing one buffer."""
    h, w = spec["height"], spec["width"]
    buffer = np.empty((h, w, 3), np.uint8)
    with open(spec["path"], "rb") as file:
        for _ in range(spec["count"]):
            file.readinto(memoryview(buffer).cast("B"))
            yield buffer


def peak_rss_mb() -> float:
    """This process's peak resident memory (VmHWM). Not ru_maxrss: on Linux that survives exec, so a
    worker would report its parent's peak."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def summary_ms(seconds: list[float]) -> dict:
    ms = np.array(seconds) * 1000
    return {"median": round(float(np.median(ms)), 3), "p95": round(float(np.percentile(ms, 95)), 3),
            "mean": round(float(ms.mean()), 3), "frames": int(ms.size)}


def python_osc_vmc_bundle(names, values):
    """One VMC blendshape frame built with python-osc's builders (the reference for sink.osc's framing):
    a /VMC/Ext/Blend/Val message per shape, then /VMC/Ext/Blend/Apply, in an immediate bundle."""
    from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
    from pythonosc.osc_message_builder import OscMessageBuilder

    bundle = OscBundleBuilder(IMMEDIATELY)
    for name, value in zip(names, values):
        message = OscMessageBuilder(address="/VMC/Ext/Blend/Val")
        message.add_arg(name)
        message.add_arg(value)
        bundle.add_content(message.build())
    bundle.add_content(OscMessageBuilder(address="/VMC/Ext/Blend/Apply").build())
    return bundle.build()
