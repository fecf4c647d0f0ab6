"""Engine throughput and per-hop latency versus a bare queue.Queue thread chain, as JSON.

Throughput: N packets from source.sine (fps 0) through K util.delay(0) nodes into sink.null,
with the runtime's operator chaining (the default: the delays and the sink run on the first
delay's thread) and without it (`chain: false`, a thread per node).
Latency: the same chain paced at a fixed rate, so queues stay short; per-hop latency is the
sink's end-to-end latency divided by the K+1 hops. The reference is the same chain built
from plain threads joined by queue.Queue, measured in the same run.

    python benchmarks/engine.py [--packets 20000] [--rate 2000]
"""

from __future__ import annotations

import argparse
import json
import queue
import threading
import time

import numpy as np

from facegraph.engine import build_graph
from facegraph.values.weights import Weights

NAMES = ("a", "b", "c")


def chain_spec(hops: int, count: int, fps: float, mode: str, chain: bool = True) -> dict:
    nodes = [{"id": "src", "type": "source.sine", "config": {"fps": fps, "count": count}}]
    previous = "src.weights"
    for i in range(hops):
        nodes.append({"id": f"n{i}", "type": "util.delay", "inputs": {"in": previous}})
        previous = f"n{i}.out"
    nodes.append({"id": "sink", "type": "sink.null", "inputs": {"in": previous}})
    return {"version": 1, "mode": mode, "chain": chain, "nodes": nodes}


def run_engine(hops: int, count: int, fps: float, mode: str, chain: bool = True) -> dict:
    graph = build_graph(chain_spec(hops, count, fps, mode, chain))
    result = graph.run()
    sink = result.stats.nodes["sink"]
    e2e = sink.end_to_end.samples() * 1e6
    return {"packets_per_s": round(sink.packets_in / result.stats.seconds),
            "received": sink.packets_in, "dropped": sum(s.dropped for s in result.stats.nodes.values()),
            "hop_us_median": round(float(np.median(e2e)) / (hops + 1), 2),
            "hop_us_p95": round(float(np.percentile(e2e, 95)) / (hops + 1), 2)}


def run_bare(hops: int, count: int, fps: float) -> dict:
    """The reference: threads and queue.Queue(256) (our default depth), the same packets, nothing else."""
    from facegraph.engine.packet import Packet

    queues = [queue.Queue(256) for _ in range(hops + 1)]
    latencies: list[float] = []
    end = object()

    def source():
        period = 1.0 / fps if fps else 0.0
        start = time.monotonic()
        for n in range(count):
            if period:
                delay = start + n * period - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            values = 0.5 + 0.5 * np.sin(2 * np.pi * 0.5 * n / 30 + np.arange(3) * np.pi / 4)
            queues[0].put(Packet(Weights(NAMES, values), n, time.monotonic(), "src"))
        queues[0].put(end)

    def stage(i):
        get, put = queues[i].get, queues[i + 1].put
        while (item := get()) is not end:
            put(item.derive(item.value))
        put(end)

    def sink():
        get = queues[hops].get
        while (item := get()) is not end:
            latencies.append(time.monotonic() - item.t)

    threads = [threading.Thread(target=source)] + [threading.Thread(target=stage, args=(i,)) for i in range(hops)]
    threads.append(threading.Thread(target=sink))
    started = time.monotonic()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    seconds = time.monotonic() - started
    e2e = np.asarray(latencies) * 1e6
    return {"packets_per_s": round(len(latencies) / seconds), "received": len(latencies),
            "hop_us_median": round(float(np.median(e2e)) / (hops + 1), 2),
            "hop_us_p95": round(float(np.percentile(e2e, 95)) / (hops + 1), 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--packets", type=int, default=20000)
    parser.add_argument("--rate", type=float, default=2000.0, help="paced rate for the latency runs")
    args = parser.parse_args()
    results = []
    latency_count = int(args.rate * 1.5)
    for hops in (1, 5, 10):
        bare_tp = run_bare(hops, args.packets, 0)
        bare_lat = run_bare(hops, latency_count, args.rate)
        row = {"hops": hops, "bare": {"packets_per_s": bare_tp["packets_per_s"],
                                      "hop_us_median": bare_lat["hop_us_median"],
                                      "hop_us_p95": bare_lat["hop_us_p95"]}}
        for mode, chain in (("offline", True), ("offline_unchained", False), ("live", True)):
            graph_mode = "live" if mode == "live" else "offline"
            tp = run_engine(hops, args.packets, 0, graph_mode, chain)
            lat = run_engine(hops, latency_count, args.rate, graph_mode, chain)
            row[mode] = {"hop_us_median": lat["hop_us_median"], "hop_us_p95": lat["hop_us_p95"],
                         "paced_dropped": lat["dropped"], "flood_received": tp["received"],
                         "flood_dropped": tp["dropped"]}
            if graph_mode == "offline":  # live drops most of a flood by design: its rate is no comparison
                row[mode] |= {"packets_per_s": tp["packets_per_s"],
                              "time_vs_bare": round(bare_tp["packets_per_s"] / tp["packets_per_s"], 3)}
        results.append(row)
    print(json.dumps({"benchmark": "engine", "packets": args.packets, "latency_rate_hz": args.rate,
                      "chains": results}, indent=2))


if __name__ == "__main__":
    main()
