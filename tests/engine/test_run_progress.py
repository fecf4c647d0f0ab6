"""`facegraph run`'s progress line: frames done / total, fps and ETA for sources that know their length."""

import io
import os
import subprocess
import sys
import time
from types import SimpleNamespace

import pytest

from facegraph.engine.run_progress import RunProgress
from facegraph.engine.stats import NodeStats
from facegraph.engine.testing import ListSource
from facegraph.plugins.sources.sine import SineSource
from tests.support import FACEGRAPH

SINE_GRAPH = """
version: 1
nodes:
  - {id: sine, type: source.sine, config: {fps: 40, count: 40}}
  - {id: out, type: sink.null, inputs: {in: sine.weights}}
"""


def runner(node):
    return SimpleNamespace(node=node, stats=NodeStats(node.id, node.type_name))


def sine(count):
    return SineSource("sine", SimpleNamespace(count=count, names=["a"], fps=0))


def test_a_log_gets_a_line_every_few_seconds_with_done_total_fps_and_eta():
    stream = io.StringIO()
    runners = [runner(sine(100))]
    shown = RunProgress(runners, stream=stream, every=0.05)
    shown.tick()
    assert stream.getvalue() == ""              # nothing in the first interval: short runs stay quiet
    time.sleep(0.06)
    runners[0].stats.packets_out = 40
    shown.tick()
    shown.tick()                                # nothing new: no second line
    runners[0].stats.packets_out = 100
    shown.finish(0)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2 and "\r" not in stream.getvalue()
    assert lines[0].startswith("frames: 40/100 (40%) ") and "/s " in lines[0] and "s left" in lines[0]
    assert lines[1].startswith("frames: done in ") and "; 100 frames, " in lines[1] and lines[1].endswith(" fps")


def test_a_log_gets_nothing_for_a_run_shorter_than_the_interval_even_at_100_percent():
    stream = io.StringIO()
    runners = [runner(sine(3))]
    shown = RunProgress(runners, stream=stream, every=5.0)
    runners[0].stats.packets_out = 3
    shown.tick()
    shown.finish(0)
    assert stream.getvalue() == ""


def test_no_progress_when_a_source_has_no_length_or_the_run_failed():
    stream = io.StringIO()
    endless = RunProgress([runner(sine(50)), runner(sine(0))], stream=stream, every=0.0)
    assert not endless.active
    endless.tick()
    endless.finish(0)
    failed = RunProgress([runner(sine(50))], stream=stream, every=0.0)
    time.sleep(0.01)
    failed.tick()
    failed.finish(1)                            # no "done" after a fatal error
    assert "done" not in stream.getvalue() and stream.getvalue().startswith("frames: 0/50")


def test_totals_of_finite_sources():
    items = ListSource("src", SimpleNamespace(items=[1, 2, 3], type="Any", fps=0))
    assert items.total() == 3 and sine(7).total() == 7 and sine(0).total() is None


def run_in_terminal(*args):
    """Run the facegraph console script with stderr on a pseudo-terminal; returns (code, what it wrote)."""
    import pty

    controller, terminal = pty.openpty()
    proc = subprocess.Popen([str(FACEGRAPH), *map(str, args)], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=terminal)
    os.close(terminal)
    chunks = []
    while True:
        try:
            data = os.read(controller, 4096)
        except OSError:                          # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(controller)
    return proc.wait(timeout=30), b"".join(chunks).decode()


@pytest.mark.skipif(sys.platform == "win32", reason="pseudo-terminals are POSIX")
def test_terminal_line_updates_in_place_and_quiet_turns_it_off(write_graph):
    graph = write_graph(SINE_GRAPH)
    code, text = run_in_terminal("run", graph)
    assert code == 0
    assert "\r\x1b[Kframes: " in text and "/40 (" in text and "frames: done in" in text and "40 frames" in text
    code, text = run_in_terminal("run", graph, "--quiet")
    assert code == 0 and "frames" not in text
