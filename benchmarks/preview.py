"""sink.preview: does a browser tab that never reads slow the graph? Prints JSON.

    .venv/bin/python benchmarks/preview.py [--packets 20000] [--rounds 3]

One offline graph (a prebuilt 640x480 noise frame + 52 weights per packet, as fast as it goes) into
sink.preview (JPEG 320 px at 30 fps, 30 states/s), in four settings measured in turn in the same
run, `rounds` times each (interleaved, each round starting at the next setting; the median is printed):
- reference: the same source into sink.null (what the graph does without a preview);
- no_viewer: the preview with no tab open;
- stalled_viewer: one WebSocket client that completed the handshake and never reads a byte;
- reading_viewer: one client that reads everything (websockets' sync client).
packets/s = packets / (source start .. the sink's last packet; polled every 2 ms, the close after it
not counted). `stalled_vs_no_viewer` is the ratio of the two.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # tests.support.preview

from websockets.sync.client import connect  # noqa: E402

import numpy as np  # noqa: E402

from facegraph.engine import Field, Output, Schema, Source  # noqa: E402
from facegraph.engine.graph import build_graph  # noqa: E402
from facegraph.engine.ports import FRAME  # noqa: E402
from facegraph.values.ports import WEIGHTS  # noqa: E402
from facegraph.engine.runtime import Runtime  # noqa: E402
from facegraph.values.weights import Weights  # noqa: E402
from tests.support.preview import raw_websocket, wait_for  # noqa: E402


class Prebuilt(Source):
    """`count` packets of prebuilt 640x480 noise frames (large JPEGs: a stalled tab fills up fast) and
    52 weights, after `Prebuilt.gate` is set; nothing is allocated per packet, so the sink's cost shows."""

    type_name = "bench.prebuilt"
    outputs = {"frame": Output(FRAME), "weights": Output(WEIGHTS)}
    config_schema = Schema(count=Field(int, 1000, min=1))
    gate = threading.Event()

    def produce(self):
        rng = np.random.default_rng(0)
        frames = [rng.integers(0, 256, (480, 640, 3), np.uint8) for _ in range(4)]
        weights = [Weights(tuple(f"shape{i:02d}" for i in range(52)), rng.random(52, np.float32)) for _ in range(4)]
        self.gate.wait()
        for n in range(self.config.count):
            yield {"frame": self.packet(frames[n % 4], n), "weights": self.packet(weights[n % 4], n)}


def spec(sink: str, packets: int) -> dict:
    config = {"jpeg_fps": 30, "rate": 30} if sink == "sink.preview" else {}
    return {"version": 1, "mode": "offline", "nodes": [
        {"id": "src", "type": "bench.prebuilt", "config": {"count": packets}},
        {"id": "pv", "type": sink, "inputs": {"frame": "src.frame", "weights": "src.weights"} if sink == "sink.preview"
         else {"in": "src.weights"}, "config": config}]}


def one_run(setting: str, packets: int) -> dict:
    gate = Prebuilt.gate = threading.Event()
    runtime = Runtime(build_graph(spec("sink.null" if setting == "reference" else "sink.preview", packets),
                                  extra_types=[Prebuilt]))
    box: dict = {}
    thread = threading.Thread(target=lambda: box.setdefault("result", runtime.run()), daemon=True)
    thread.start()
    node = runtime.graph.nodes["pv"]
    client = reader = None
    if setting != "reference":
        wait_for(lambda: hasattr(node, "url"), "the preview did not open")
        port = node.server.port
        if setting == "stalled_viewer":
            client, status = raw_websocket(port, f"127.0.0.1:{port}", f"http://127.0.0.1:{port}")
            assert " 101 " in status, status
        elif setting == "reading_viewer":
            client = connect(f"ws://127.0.0.1:{port}/ws", origin=f"http://127.0.0.1:{port}", max_size=None)

            def drain():
                try:
                    for _ in client:
                        pass
                except Exception:   # the server closing at the end of the run
                    pass

            reader = threading.Thread(target=drain, daemon=True)
            reader.start()
        if setting != "no_viewer":
            wait_for(lambda: node.server.has_viewers(), "the viewer did not register")
    sink = runtime.runners["pv"].stats
    start = time.perf_counter()
    gate.set()
    while sink.packets_in < packets and thread.is_alive():   # until the last packet is in, not the
        time.sleep(0.002)                                    # teardown (closing sockets) after it
    seconds = time.perf_counter() - start
    thread.join()
    out = {"packets_per_s": round(packets / seconds, 1)}
    if setting != "reference":
        out["dropped_for_viewer"] = node.server.dropped_total()
    if client is not None:
        client.close()
    assert box["result"].exit_code == 0, box["result"].message
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--packets", type=int, default=20000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    settings = ("reference", "no_viewer", "stalled_viewer", "reading_viewer")
    runs: dict[str, list[dict]] = {s: [] for s in settings}
    for round_ in range(args.rounds):
        # interleaved, and each round starts at another setting: load changes and any effect of the
        # previous run's teardown hit every setting alike
        for setting in settings[round_ % 4:] + settings[:round_ % 4]:
            runs[setting].append(one_run(setting, args.packets))
    result = {s: {"packets_per_s": statistics.median(r["packets_per_s"] for r in rs),
                  "runs": [r["packets_per_s"] for r in rs],
                  **({"dropped_for_viewer": [r["dropped_for_viewer"] for r in rs]} if s != "reference" else {})}
              for s, rs in runs.items()}
    result["stalled_vs_no_viewer"] = round(result["stalled_viewer"]["packets_per_s"]
                                           / result["no_viewer"]["packets_per_s"], 3)
    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    result["packets"], result["commit"], result["load_average"] = args.packets, commit, os.getloadavg()[0]
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
