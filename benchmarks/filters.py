"""Jitter and lag of filter.one_euro (and filter.ema) on a noisy source.sine, next to a moving average.

The reference is a plain causal moving average whose window gives the same lag as the
filter under test, measured in the same run: at equal lag, lower jitter is better.

    .venv/bin/python benchmarks/filters.py [--frames 1800] [--noise 0.05] [--freq 0.5]

Prints JSON. Signals: source.sine's own packets (fps 0, so its rate is 30), restamped
t = seq / 30 so the filters see a steady 30 fps clock; 3 channels, seeded noise.
- moving: freq `--freq`. lag = peak of the cross-correlation with the clean signal
  (sub-frame); jitter = std(output - clean), noise plus the cost of lagging;
  noise = std(output - clean delayed by the lag), the noise left once the delay is removed.
- still: freq 0 (constant channels): jitter = std(output - clean) when the face does not move.
All figures are averaged over the channels and leave out the first 60 frames.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from facegraph.engine import Packet
from facegraph.engine.testing import run_graph
from facegraph.plugins.filters.measure import error, jitter, lag_frames, moving_average

RATE = 30.0
SKIP = 60  # frames left out of the figures while filters settle
CASES = [
    ("filter.one_euro", {}),  # the defaults
    ("filter.one_euro", {"min_cutoff": 1.0, "beta": 2.0}),
    ("filter.one_euro", {"min_cutoff": 1.0, "beta": 0.5}),
    ("filter.one_euro", {"min_cutoff": 0.5, "beta": 10.0}),
    ("filter.one_euro", {"min_cutoff": 2.0, "beta": 5.0}),
    ("filter.one_euro", {"min_cutoff": 1.0, "beta": 0.0}),
    ("filter.ema", {"tau": 0.05}),
    ("filter.ema", {"tau": 0.1}),
]


def collect(nodes: list[dict], bucket: str) -> list[Packet]:
    last = nodes[-1]
    port = "weights" if last["type"] == "source.sine" else "out"
    run = run_graph(nodes, f"{last['id']}.{port}")
    if run.exit_code != 0:
        raise SystemExit(run.message)
    return run.packets


def sine(frames: int, noise: float, freq: float, seed: int = 1) -> tuple[list[Packet], np.ndarray]:
    """source.sine's noisy packets (restamped at 30 fps) and the clean signal."""
    config = {"names": ["a", "b", "c"], "fps": 0, "count": frames, "freq": freq, "noise": noise, "seed": seed}
    packets = collect([{"id": "src", "type": "source.sine", "config": config}], "sine")
    stamped = [Packet(p.value, p.seq, p.seq / RATE, "src") for p in packets]
    n = np.arange(frames)[:, None]
    clean = 0.5 + 0.5 * np.sin(2 * math.pi * freq * n / RATE + np.arange(3) * math.pi / 4)
    return stamped, clean


def values(packets: list[Packet]) -> np.ndarray:
    return np.stack([p.value.values for p in packets]).astype(np.float64)


def run_filter(type_name: str, config: dict, packets: list[Packet]) -> np.ndarray:
    return values(collect([{"id": "src", "type": "testing.list", "config": {"items": packets, "type": "Weights"}},
                           {"id": "f", "type": type_name, "config": config, "inputs": {"in": "src.out"}}],
                          type_name))


def figures(moving: np.ndarray, still: np.ndarray, signals: dict) -> dict:
    clean_m, clean_s = signals["moving"][1], signals["still"][1]
    lag = lag_frames(moving, clean_m, skip=SKIP)
    return {"lag_ms": round(lag / RATE * 1000, 1), "jitter_moving": round(error(moving, clean_m, SKIP), 4),
            "noise_moving": round(jitter(moving, clean_m, lag, SKIP), 4),
            "jitter_still": round(error(still, clean_s, SKIP), 4)}


def matched_moving_average(target_lag_ms: float, signals: dict) -> dict:
    """The moving average whose measured lag is nearest the filter's."""
    noisy_m, noisy_s = (values(signals[k][0]) for k in ("moving", "still"))
    best = None
    for window in range(1, 61):
        row = figures(moving_average(noisy_m, window), moving_average(noisy_s, window), signals)
        if best is None or abs(row["lag_ms"] - target_lag_ms) < abs(best["lag_ms"] - target_lag_ms):
            best = {"window": window, **row}
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1800)
    parser.add_argument("--noise", type=float, default=0.05)
    parser.add_argument("--freq", type=float, default=0.5)
    args = parser.parse_args()
    signals = {"moving": sine(args.frames, args.noise, args.freq), "still": sine(args.frames, args.noise, 0.0)}
    rows = []
    for type_name, config in CASES:
        started = time.perf_counter()
        moving = run_filter(type_name, config, signals["moving"][0])
        seconds = time.perf_counter() - started
        still = run_filter(type_name, config, signals["still"][0])
        row = {"filter": type_name, "config": config, **figures(moving, still, signals)}
        row["moving_average_same_lag"] = matched_moving_average(row["lag_ms"], signals)
        row["packets_per_s"] = round(args.frames / seconds)
        rows.append(row)
    raw = figures(values(signals["moving"][0]), values(signals["still"][0]), signals)
    print(json.dumps({"signal": {"source": "source.sine", "channels": 3, "frames": args.frames, "rate": RATE,
                                 "freq_hz": args.freq, "noise_std": args.noise},
                      "raw": raw, "results": rows}, indent=2))


if __name__ == "__main__":
    main()
