"""Live delay: the shipped webcam graphs on a paced clip, capture -> sink p50/p95/p99 and each node's share; prints JSON.

    benchmarks/setup_reference.sh            # once: MediaPipe in its own venv (or FACEGRAPH_MP_VENV=...)
    .venv/bin/python benchmarks/latency.py   # [--frames 300] [--fps 30] [--graphs webcam_rig_vmc,...]
                                             # [--backends litert,openvino] [--mirror shipped|on|off|both]
                                             # [--chain shipped|on|off|both] [--repeats 1] [--no-reference]
    .venv/bin/python benchmarks/latency.py --soak 10   # the first graph on the looping clip for 10 minutes:
                                             # RSS and the window's p95 every 30 s, then the RSS verdict

Each graph's camera is replaced by `source.video realtime: true` on a clip of the sample portrait
panning, turning and zooming (benchmarks/frames.py), so frames arrive at `--fps` as a camera's
would and `t` is their capture time; its UDP sinks send to a receiver thread of this process
(sink.ifacialmocap after the app's request). Per run: capture -> the sink's end of processing
(the runtime's end-to-end recorder) p50/p95/p99/max, frames dropped anywhere, each node's
processing p50/p95, and the landmark model alone (the same backend and threads, on the same
crops' size, paced the same), and mirror averaging's two readings done three ways against one
reading (`mirror_ways_ms`: beside each other, as a batch of 2, in turn). Beside it, in the same run and interleaved: MediaPipe's
FaceLandmarker `detect_for_video` per frame on the same frames at the same pace (its own
process, benchmarks/mp_worker.py). The first `--warmup` frames of every run are left out.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from _reference import MP_WORKER, reference_python, run_worker, write_raw_frames  # noqa: E402

from facegraph.engine import build_graph, models  # noqa: E402
from facegraph.plugins.face.mediapipe.bundle import MODEL_NAME  # noqa: E402
from facegraph.engine.spec import load_spec  # noqa: E402
from facegraph.engine.inference import openvino_available  # noqa: E402
from facegraph.engine.runtime import Runtime  # noqa: E402
from facegraph.plugins.face.mediapipe import bundle  # noqa: E402
from facegraph.plugins.net.udp_peer import free_udp_port  # noqa: E402

LIVE_GRAPHS = ("webcam_rig_vmc", "webcam_vmc", "webcam_vrm_vmc", "webcam_livelink", "webcam_ifacialmocap")
UDP_SINKS = ("sink.osc", "sink.livelink", "sink.ifacialmocap")
IFM_REQUEST = b"iFacialMocap_sahuasouryya9218sauhuiayeta91555dy3719"


class Receiver:
    """A UDP socket on 127.0.0.1 read by a thread: the receiving app, so nothing is refused."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.datagrams = 0
        self.stopping = False
        self.thread = threading.Thread(target=self._drain, daemon=True)
        self.thread.start()

    def _drain(self):
        while not self.stopping:
            try:
                self.sock.recv(65536)
                self.datagrams += 1
            except TimeoutError:
                continue
            except OSError:
                return

    def close(self):
        self.stopping = True
        self.thread.join(2)
        self.sock.close()


def shipped_graph(name: str, clip: Path, backend: str, mirror: bool | None, chain: bool | None,
                  receiver: Receiver):
    """The shipped graph's spec: camera -> paced clip, UDP sinks -> `receiver`; and the iFacialMocap ports to ask."""
    spec = load_spec(ROOT / "graphs" / f"{name}.yaml")
    ask = []
    for node in spec.nodes:
        if node.type == "source.camera":
            node.type, node.config = "source.video", {"path": str(clip), "realtime": True}
        elif node.type == "landmarks.facemesh":
            node.config["backend"] = backend
            if mirror is not None:
                node.config["mirror"] = mirror
        elif node.type in ("sink.osc", "sink.livelink"):
            node.config.update(host="127.0.0.1", port=receiver.port)
        elif node.type == "sink.ifacialmocap":
            port = free_udp_port()
            node.config.update(port=port, reply_port=receiver.port, rate=0)
            ask.append(port)
        model = node.config.get("model")
        if isinstance(model, str) and model.startswith("graphs/"):
            node.config["model"] = str(ROOT / model)
    if chain is not None:
        spec.chain = chain
    return spec, ask


def percentiles_ms(seconds: np.ndarray) -> dict:
    ms = np.asarray(seconds) * 1000.0
    if not ms.size:
        return {"frames": 0}
    p50, p95, p99 = np.percentile(ms, [50, 95, 99])
    return {"p50": round(float(p50), 2), "p95": round(float(p95), 2), "p99": round(float(p99), 2),
            "max": round(float(ms.max()), 2), "frames": int(ms.size)}


def run_graph(name: str, clip: Path, frames: int, backend: str, mirror: bool | None, chain: bool | None,
              warmup: int) -> dict:
    receiver = Receiver()
    try:
        spec, ask = shipped_graph(name, clip, backend, mirror, chain, receiver)
        runtime = Runtime(build_graph(spec))
        asker = threading.Thread(target=_ask, args=(ask, runtime), daemon=True)
        asker.start()
        result = runtime.run()
    finally:
        receiver.close()
    nodes = result.stats.nodes
    sinks = [n for n in nodes.values() if n.end_to_end is not None and n.end_to_end.count]
    e2e = sinks[0].end_to_end if sinks else None
    samples = e2e.recent(e2e.count - warmup) if e2e is not None else np.zeros(0)
    mesh = next((node for node in spec.nodes if node.type == "landmarks.facemesh"), None)
    return {"graph": name, "backend": backend, "mirror": bool(mesh and mesh.config.get("mirror")),
            "chain": getattr(spec, "chain", "shipped"), "exit_code": result.exit_code,
            "capture_to_sink_ms": percentiles_ms(samples),
            "dropped": sum(n.dropped for n in nodes.values()), "errors": sum(n.errors for n in nodes.values()),
            "frames_in": nodes[next(iter(nodes))].packets_out, "datagrams_received": receiver.datagrams,
            "nodes_ms": {nid: n.processing.summary_ms() for nid, n in nodes.items()
                         if n.processing.count and nid != next(iter(nodes))}}


def _ask(ports: list[int], runtime: Runtime) -> None:
    """Play the iFacialMocap receiver app: request the stream until the graph stops."""
    if not ports:
        return
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        while not runtime.stop_event.is_set():
            for port in ports:
                s.sendto(IFM_REQUEST, ("127.0.0.1", port))
            time.sleep(0.5)


def model_alone(task: str, backend: str, frames: int, fps: float, warmup: int) -> dict:
    """The landmark model's own time: one 256x256 crop per frame at the graph's pace, 1 thread."""
    model = bundle.load(task, bundle.LANDMARKS, 1, backend)
    crop = (np.random.default_rng(0).random((1, 256, 256, 3)) * 0.5 + 0.25).astype(np.float32)
    times, step, due = [], 1.0 / fps, time.perf_counter()
    for _ in range(frames):
        due += step
        time.sleep(max(0.0, due - time.perf_counter()))
        start = time.perf_counter()
        model.run(crop)
        times.append(time.perf_counter() - start)
    return percentiles_ms(np.array(times[warmup:]))


def soak(name: str, clip: Path, backend: str, minutes: float, interval: float = 30.0, warmup: float = 60.0) -> dict:
    """The graph on the looping clip for `minutes`: a JSON line per interval, then RSS growth per 10 minutes."""
    from soak import rss_mb

    receiver = Receiver()
    spec, ask = shipped_graph(name, clip, backend, None, None, receiver)
    next(n for n in spec.nodes if n.type == "source.video").config["loop"] = True
    runtime = Runtime(build_graph(spec))
    threading.Thread(target=_ask, args=(ask, runtime), daemon=True).start()
    runner = threading.Thread(target=runtime.run, daemon=True)
    runner.start()
    sink = next(r.stats for r in runtime.runners.values() if r.stats.end_to_end is not None)
    start, seen, rows = time.monotonic(), 0, []
    while time.monotonic() - start < minutes * 60 and runner.is_alive():
        time.sleep(interval)
        count = sink.end_to_end.count
        window = sink.end_to_end.recent(count - seen)
        seen = count
        row = {"t_s": round(time.monotonic() - start, 1), "rss_mb": round(rss_mb(), 2), "frames": count,
               "p95_ms": percentiles_ms(window).get("p95"),
               "dropped": sum(e.dropped for r in runtime.runners.values() for e in r.inbox.edges),
               "errors": sum(r.stats.errors for r in runtime.runners.values())}
        rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)
    runtime.request_stop()
    runner.join(10)
    receiver.close()
    after = [r for r in rows if r["t_s"] >= warmup]
    growth = None
    if len(after) >= 2:
        growth = (after[-1]["rss_mb"] - after[0]["rss_mb"]) * 600.0 / (after[-1]["t_s"] - after[0]["t_s"])
    return {"soak_minutes": minutes, "graph": name, "backend": backend, "rows": rows,
            "rss_growth_mb_per_10min": None if growth is None else round(growth, 3),
            "ok": growth is not None and growth < 5.0}   # the bound: 0.5 MB a minute


def _batched(task: str, backend: str, threads: int):
    """A `run(batch)` of the landmark model resized to a batch of 2 (LiteRT resize; OpenVINO reshape)."""
    content = bundle.member(task, bundle.LANDMARKS)
    if backend == "litert":
        from ai_edge_litert.interpreter import Interpreter

        it = Interpreter(model_content=content, num_threads=threads)
        index = it.get_input_details()[0]["index"]
        it.resize_tensor_input(index, [2, 256, 256, 3])
        it.allocate_tensors()

        def run(batch):
            it.set_tensor(index, batch)
            it.invoke()
        return run
    import openvino as ov

    from facegraph.engine.inference import _openvino_read

    core, model = _openvino_read(content, "landmarks")
    model = model.clone()
    model.reshape({model.inputs[0].any_name: [2, 256, 256, 3]})
    request = core.compile_model(model, "CPU", {"PERFORMANCE_HINT": "LATENCY", "INFERENCE_PRECISION_HINT": "f32",
                                                 "ENABLE_CPU_PINNING": False,
                                                 "INFERENCE_NUM_THREADS": threads}).create_infer_request()
    return lambda batch: request.infer({0: batch})


def mirror_ways(task: str, backend: str, frames: int, fps: float, warmup: int) -> dict:
    """One frame's landmark readings, paced at `fps`, five ways: one reading (1 and 2 threads) and
    both readings of mirror averaging beside each other (two instances, a thread each: the node's
    way), in one batch of 2 (2 threads) and one after the other (2 threads each)."""
    from concurrent.futures import ThreadPoolExecutor

    crop = (np.random.default_rng(0).random((1, 256, 256, 3)) * 0.5 + 0.25).astype(np.float32)
    pair = np.ascontiguousarray(np.concatenate([crop, crop[:, :, ::-1]]))
    one_1, one_2 = (bundle.load(task, bundle.LANDMARKS, t, backend) for t in (1, 2))
    first, second = (bundle.load(task, bundle.LANDMARKS, 1, backend) for _ in range(2))
    beside = ThreadPoolExecutor(1)
    batch = _batched(task, backend, 2)

    def side_by_side():
        pending = beside.submit(second.run, pair[1:])
        first.run(pair[:1])
        pending.result()

    ways = {"one_reading_1_thread": lambda: one_1.run(crop), "one_reading_2_threads": lambda: one_2.run(crop),
            "mirror_beside": side_by_side, "mirror_batch_of_2": lambda: batch(pair),
            "mirror_in_turn_2_threads": lambda: (one_2.run(pair[:1]), one_2.run(pair[1:]))}
    times: dict[str, list[float]] = {name: [] for name in ways}
    step, due = 1.0 / fps, time.perf_counter()
    for i in range(frames):
        for name, way in ways.items():   # interleaved: each frame slot runs every way once
            due += step / len(ways)
            time.sleep(max(0.0, due - time.perf_counter()))
            start = time.perf_counter()
            way()
            if i >= warmup:
                times[name].append(time.perf_counter() - start)
    beside.shutdown()
    return {name: percentiles_ms(np.array(t)) for name, t in times.items()}


def write_clip(sequence: list[np.ndarray], fps: float, path: Path) -> None:
    import cv2

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, sequence[0].shape[1::-1])
    for frame in sequence:
        writer.write(frame)
    writer.release()


def choices(value: str, shipped_means: bool | None) -> list[bool | None]:
    return {"shipped": [shipped_means], "on": [True], "off": [False], "both": [True, False]}[value]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--warmup", type=int, default=15, help="first frames of each run left out")
    parser.add_argument("--graphs", default="webcam_rig_vmc", help=f"comma-separated, among {', '.join(LIVE_GRAPHS)}")
    parser.add_argument("--backends", default="litert", help="comma-separated: litert, openvino")
    parser.add_argument("--mirror", default="shipped", choices=("shipped", "on", "off", "both"))
    parser.add_argument("--chain", default="shipped", choices=("shipped", "on", "off", "both"))
    parser.add_argument("--repeats", type=int, default=1, help="rounds; every setting once per round, interleaved")
    parser.add_argument("--no-reference", action="store_true", help="skip MediaPipe (no reference venv)")
    parser.add_argument("--soak", type=float, default=0.0, metavar="MINUTES",
                        help="instead: run the first graph on the looping clip this long and report memory")
    args = parser.parse_args()
    graphs = [g.strip() for g in args.graphs.split(",") if g.strip()]
    unknown = [g for g in graphs if g not in LIVE_GRAPHS]
    if unknown:
        parser.error(f"--graphs: unknown {unknown}; expected among {', '.join(LIVE_GRAPHS)}")
    backends = [b.strip() for b in args.backends.split(",") if b.strip()]
    if any(b not in ("litert", "openvino") for b in backends):
        parser.error(f"--backends: expected litert and/or openvino, found {backends}")
    if "openvino" in backends and not openvino_available():
        parser.error("--backends openvino: the openvino package is not installed (pip install facegraph[openvino])")

    import frames as inputs

    task = str(models.ensure(MODEL_NAME))
    mp_python = None if args.no_reference or args.soak else reference_python()
    sequence = list(inputs.sequence("mixed", args.frames, (640, 480)))
    out: dict = {"benchmark": "latency", "frames": args.frames, "fps": args.fps, "warmup_frames": args.warmup,
                 "cpu_count": os.cpu_count(), "load_average_at_start": [round(x, 2) for x in os.getloadavg()],
                 "runs": [], "model_alone_ms": {}, "mediapipe_ms": []}
    with tempfile.TemporaryDirectory(prefix="facegraph-latency-") as tmp:
        clip = Path(tmp) / "clip.avi"
        write_clip(sequence, args.fps, clip)
        if args.soak:
            print(json.dumps({**out, **soak(graphs[0], clip, backends[0], args.soak)}, indent=1))
            return
        spec = Path(tmp) / "frames.json"
        spec.write_text(json.dumps(write_raw_frames(Path(tmp) / "frames.u8", sequence)))
        for _ in range(args.repeats):
            if mp_python is not None:
                result = run_worker([mp_python, str(MP_WORKER), "timing", task, str(spec), "--pace", str(args.fps)])
                out["mediapipe_ms"].append(percentiles_ms(np.array(result["latencies"][args.warmup:])))
            for backend in backends:
                out["model_alone_ms"].setdefault(backend, []).append(
                    model_alone(task, backend, args.frames, args.fps, args.warmup))
                out.setdefault("mirror_ways_ms", {}).setdefault(backend, []).append(
                    mirror_ways(task, backend, args.frames // 2, args.fps / 2, args.warmup))
                for name in graphs:
                    for mirror in choices(args.mirror, None):
                        for chain in choices(args.chain, None):
                            row = run_graph(name, clip, args.frames, backend, mirror, chain, args.warmup)
                            out["runs"].append(row)
                            print(json.dumps(row), file=sys.stderr, flush=True)
    out["load_average_at_end"] = [round(x, 2) for x in os.getloadavg()]
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
