"""Soak: a live graph for N minutes; RSS and p95 latency every 10 s as JSON lines, then a verdict.

Two live graphs in one process, as a split graph runs: source.sine (52 channels, --fps) ->
filter.one_euro -> sink.zmq on 127.0.0.1, and source.zmq -> filter.ema -> sink.null. Every
interval prints the process RSS and the p95 end-to-end latency (capture -> the receiving sink,
one machine's monotonic clock) of the packets of that interval. The last line is the verdict:
RSS growth after the warm-up, scaled to 10 minutes, must stay under 1 MB.

    python benchmarks/soak.py [--minutes 10] [--fps 500] [--interval 10] [--warmup 60]
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import threading
import time

import numpy as np

from facegraph.engine import build_graph
from facegraph.engine.runtime import Runtime

NAMES = [f"shape{i:02d}" for i in range(52)]


def rss_mb() -> float:
    """Resident set size of this process (Linux /proc)."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def graphs(fps: float, port: int):
    endpoint = f"tcp://127.0.0.1:{port}"
    sender = build_graph({"version": 1, "mode": "live", "nodes": [
        {"id": "src", "type": "source.sine", "config": {"names": NAMES, "fps": fps, "noise": 0.01}},
        {"id": "smooth", "type": "filter.one_euro", "inputs": {"in": "src.weights"}},
        {"id": "out", "type": "sink.zmq", "inputs": {"in": "smooth.out"}, "config": {"endpoint": endpoint}}]})
    receiver = build_graph({"version": 1, "mode": "live", "nodes": [
        {"id": "rx", "type": "source.zmq", "config": {"endpoint": endpoint}},
        {"id": "ema", "type": "filter.ema", "inputs": {"in": "rx.out"}},
        {"id": "sink", "type": "sink.null", "inputs": {"in": "ema.out"}}]})
    return Runtime(sender), Runtime(receiver)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--fps", type=float, default=500.0)
    parser.add_argument("--interval", type=float, default=10.0, help="seconds between lines")
    parser.add_argument("--warmup", type=float, default=60.0, help="seconds before RSS growth counts")
    args = parser.parse_args()

    send, receive = graphs(args.fps, free_port())
    threads = [threading.Thread(target=r.run, daemon=True) for r in (receive, send)]
    for t in threads:
        t.start()
        time.sleep(0.5)   # the receiver connects first; ZeroMQ reconnects anyway
    sink = receive.runners["sink"].stats
    start = time.monotonic()
    seen, rows = 0, []
    while (elapsed := time.monotonic() - start) < args.minutes * 60:
        time.sleep(args.interval)
        elapsed = time.monotonic() - start
        count = sink.end_to_end.count
        window = sink.end_to_end.recent(count - seen) * 1000.0
        seen = count
        row = {"t_s": round(elapsed, 1), "rss_mb": round(rss_mb(), 2), "received": sink.packets_in,
               "p95_ms": round(float(np.percentile(window, 95)), 3) if window.size else None,
               "dropped": sum(r.stats.dropped for r in receive.runners.values()),
               "errors": sum(r.stats.errors for r in receive.runners.values())}
        rows.append(row)
        print(json.dumps(row), flush=True)
    for runtime in (send, receive):
        runtime.request_stop()
    for t in threads:
        t.join(5)
    after = [r for r in rows if r["t_s"] >= args.warmup]
    growth = None
    if len(after) >= 2 and after[-1]["t_s"] > after[0]["t_s"]:
        span = after[-1]["t_s"] - after[0]["t_s"]
        growth = (after[-1]["rss_mb"] - after[0]["rss_mb"]) * 600.0 / span
    p95s = [r["p95_ms"] for r in after if r["p95_ms"] is not None]
    print(json.dumps({"summary": True, "minutes": args.minutes, "fps": args.fps,
                      "rss_warm_mb": after[0]["rss_mb"] if after else None,
                      "rss_end_mb": rows[-1]["rss_mb"] if rows else None,
                      "rss_growth_mb_per_10min": round(growth, 3) if growth is not None else None,
                      "p95_ms_median_of_windows": round(float(np.median(p95s)), 3) if p95s else None,
                      "p95_ms_worst_window": max(p95s) if p95s else None,
                      "received": sink.packets_in,
                      "ok": growth is not None and growth < 1.0}), flush=True)


if __name__ == "__main__":
    main()
