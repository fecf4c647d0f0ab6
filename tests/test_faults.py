"""Fault injection on a real `facegraph run`: a file-size limit (a full disk), SIGINT/SIGTERM mid-take, lost packets.

Each take must be complete up to its last full row, and the exit status must say what happened
(docs/graphs.md): 1 for a write failure, 130/143 for the signals, 3 when a sink counted errors.
"""

from __future__ import annotations

import csv
import json
import math
import os
import resource
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from facegraph.engine import build_graph
from facegraph.engine.testing import TESTING_TYPES
from facegraph.values.weights import Weights
from tests.support import FACEGRAPH

NAMES = [f"s{i:02d}" for i in range(20)]


def graph_file(tmp_path: Path, sink: dict, mode: str, count: int, fps: float) -> Path:
    graph = {"version": 1, "mode": mode, "nodes": [
        {"id": "sine", "type": "source.sine", "config": {"names": NAMES, "fps": fps, "count": count}},
        {"id": "out", **sink}]}
    path = tmp_path / "graph.yaml"
    path.write_text(json.dumps(graph))   # JSON is YAML
    return path


def sink(kind: str, path: Path, **config) -> dict:
    port = "weights" if kind == "sink.csv" else "in"
    return {"type": kind, "inputs": {port: "sine.weights"}, "config": {"path": str(path), **config}}


def complete_rows(kind: str, path: Path) -> int:
    """The number of data rows; fails on a cut or malformed row."""
    text = path.read_text()
    assert text == "" or text.endswith("\n"), f"{path.name} ends mid-row: {text[-40:]!r}"
    if kind == "sink.csv":
        rows = list(csv.reader(text.splitlines()))
        assert rows[0] == ["frame", "time", *NAMES]
        assert all(len(row) == 2 + len(NAMES) and all(math.isfinite(float(v)) for v in row) for row in rows[1:])
        return len(rows) - 1
    lines = [json.loads(line) for line in text.splitlines()]
    assert all(sorted(line["value"]) == NAMES for line in lines)
    return len(lines)


def limit_file_size(limit: int):
    def apply():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # a write past the limit fails with EFBIG, as a full disk
    return apply


@pytest.mark.parametrize("kind", ["sink.csv", "sink.jsonl"])
def test_a_file_size_limit_mid_take_is_exit_1_and_the_file_ends_at_a_full_row(tmp_path, kind):
    out = tmp_path / f"take.{kind[5:]}"
    graph = graph_file(tmp_path, sink(kind, out), "offline", 20_000, 0)
    done = subprocess.run([str(FACEGRAPH), "run", str(graph), "--quiet"], capture_output=True, text=True,
                          timeout=120, preexec_fn=limit_file_size(150_000))
    assert done.returncode == 1, done.stderr
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("facegraph: node 'out'") and "cannot write" in last and "File too large" in last
    assert "Traceback" not in done.stderr
    rows = complete_rows(kind, out)
    assert 0 < rows < 20_000 and out.stat().st_size <= 150_000


@pytest.mark.parametrize("kind, signum, status", [("sink.csv", signal.SIGINT, 130), ("sink.jsonl", signal.SIGTERM, 143),
                                                  ("sink.csv", signal.SIGTERM, 143)])
def test_a_signal_mid_take_drains_and_closes_the_take_with_its_status(tmp_path, kind, signum, status):
    out = tmp_path / f"take.{kind[5:]}"
    config = {"flush_interval": 0.05} if kind == "sink.csv" else {}
    graph = graph_file(tmp_path, sink(kind, out, **config), "live", 0, 200)
    proc = subprocess.Popen([str(FACEGRAPH), "run", str(graph), "--quiet"], stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not (out.exists() and out.read_text().count("\n") >= 20):   # mid-take: rows are landing
            assert proc.poll() is None and time.monotonic() < deadline, "the take never started"
            time.sleep(0.05)
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == status, err
    rows = complete_rows(kind, out)
    unit = "rows" if kind == "sink.csv" else "lines"
    assert f"wrote {rows} {unit} to {out}" in err   # what the sink says is what the file holds


def test_a_sink_that_counted_errors_makes_the_run_exit_3():
    good = Weights(("a",), np.array([0.5], np.float32))
    bad = Weights(("a",), np.array([np.nan], np.float32))          # sink.csv refuses NaN rows
    result = build_graph({"version": 1, "nodes": [
        {"id": "src", "type": "testing.list", "config": {"items": [good, bad, good], "type": "Weights"}},
        {"id": "take", "type": "sink.csv", "inputs": {"weights": "src.out"},
         "config": {"path": os.devnull, "overwrite": True}}]}, extra_types=TESTING_TYPES).run()
    assert result.exit_code == 3
    assert result.message.startswith("finished, but sink 'take' counted 1 error")


def test_a_clean_run_is_still_exit_0(tmp_path):
    out = tmp_path / "take.csv"
    done = subprocess.run([str(FACEGRAPH), "run", str(graph_file(tmp_path, sink("sink.csv", out), "offline", 50, 0)),
                           "--quiet"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert complete_rows("sink.csv", out) == 50
