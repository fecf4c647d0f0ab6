"""Hand-written parts against the maintained library that does the same, in one run; prints JSON.

    .venv/bin/python benchmarks/libraries.py [--frames 2000] [--updates 200000]

- osc: one VMC frame of 52 blendshapes, sink.osc's encoder (the bundle, its bones and /VMC/Ext
  messages) against python-osc's OscBundleBuilder building the 52 /VMC/Ext/Blend/Val messages and
  Apply alone (less work), microseconds per frame.
- progress: engine/progress.py's Progress against tqdm on a log file (not a terminal): nanoseconds
  per update, and what each writes there (lines, carriage returns).
"""

from __future__ import annotations

import argparse
import io
import json
import time

import numpy as np

from _reference import python_osc_vmc_bundle
from facegraph.plugins.sinks.osc import OscSink
from facegraph.values.arkit import NAMES
from facegraph.values.weights import Weights


def per_call(function, count: int) -> float:
    start = time.perf_counter()
    for _ in range(count):
        function()
    return (time.perf_counter() - start) / count


def osc(frames: int) -> dict:
    weights = Weights(tuple(NAMES[1:]) + ("tongueOut",), np.linspace(0, 1, 52, dtype=np.float32))
    node = OscSink("osc", OscSink.config_schema.validate({"port": 9, "protocol": "vmc"}))
    node.open(None)

    def python_osc():
        return python_osc_vmc_bundle(weights.names, weights.values.tolist()).dgram

    try:
        ours = per_call(lambda: node.datagrams(weights), frames)
        theirs = per_call(python_osc, frames)
        return {"sink_osc_us_per_frame": round(ours * 1e6, 1), "python_osc_builder_us_per_frame": round(theirs * 1e6, 1),
                "ratio": round(theirs / ours, 1), "sink_osc_bytes": sum(map(len, node.datagrams(weights))),
                "python_osc_bytes": len(python_osc())}
    finally:
        node.close()


def progress(updates: int) -> dict:
    from tqdm import tqdm

    from facegraph.engine.progress import Progress

    ours_log, tqdm_log = io.StringIO(), io.StringIO()
    line = Progress("run", updates, stream=ours_log)
    bar = tqdm(total=updates, file=tqdm_log, mininterval=2.0)
    ours = per_call(lambda: line.update(updates // 2), updates)
    theirs = per_call(lambda: bar.update(0), updates)
    bar.close()
    return {"progress_ns_per_update": round(ours * 1e9), "tqdm_ns_per_update": round(theirs * 1e9),
            "log_file": {"progress": {"lines": ours_log.getvalue().count("\n"), "carriage_returns": ours_log.getvalue().count("\r")},
                         "tqdm": {"lines": tqdm_log.getvalue().count("\n"), "carriage_returns": tqdm_log.getvalue().count("\r")}}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--updates", type=int, default=200000)
    args = parser.parse_args()
    print(json.dumps({"osc": osc(args.frames), "progress": progress(args.updates)}, indent=2))


if __name__ == "__main__":
    main()
