"""sink.csv: plain takes, Epic's Live Link Face layout read back like Epic's importer, overwrite, SIGINT."""

import json
import signal
import time

import numpy as np

from facegraph.engine.testing import run_node
from facegraph.values.weights import Weights
from tests.fakes.livelink_csv import LLF_HEADER, read_like_epic
from tests.support import ARKIT, start_facegraph, write_graph_file


def weights(names, values):
    return Weights(tuple(names), np.asarray(values, np.float32))


def test_plain_take_columns_frame_time_values(tmp_path):
    from facegraph.engine import Packet
    path = tmp_path / "takes" / "a.csv"
    items = [Packet(weights(["jawOpen", "smile"], [0.25 * i, 1 - 0.25 * i]), 10 + i, 100.0 + i / 30, "s")
             for i in range(4)]
    result = run_node("sink.csv", {"path": str(path)}, items, input_type="Weights")
    assert result.exit_code == 0
    lines = path.read_text().splitlines()
    assert lines[0] == "frame,time,jawOpen,smile"
    assert lines[1:] == [f"{10 + i},{i / 30:.6f},{0.25 * i:.6f},{1 - 0.25 * i:.6f}" for i in range(4)]


def test_a_name_with_a_comma_or_quote_stays_one_column(tmp_path):
    import csv

    path = tmp_path / "q.csv"
    names = ["mouth,left", 'say "ah"', "plain"]
    assert run_node("sink.csv", {"path": str(path)}, [weights(names, [0.1, 0.2, 0.3])], input_type="Weights").exit_code == 0
    rows = list(csv.reader(path.open(newline="")))
    assert rows[0] == ["frame", "time", *names] and len(rows[1]) == 5


def test_reordered_names_are_mapped_and_bad_packets_refused(tmp_path):
    path = tmp_path / "a.csv"
    items = [weights(["a", "b"], [0.1, 0.2]), weights(["b", "a"], [0.4, 0.3]),
             weights(["a", "c"], [0.5, 0.5]), weights(["a", "b"], [float("nan"), 0.1]), weights(["a", "b"], [1, 1])]
    result = run_node("sink.csv", {"path": str(path)}, items, input_type="Weights")
    assert result.stats.nodes["node"].errors == 2
    rows = [line.split(",") for line in path.read_text().splitlines()[1:]]
    assert [r[0] for r in rows] == ["0", "1", "4"]
    assert rows[1][2:] == ["0.300000", "0.400000"]


def test_refuses_to_overwrite_unless_asked(tmp_path, write_graph, cli):
    path = tmp_path / "take.csv"
    path.write_text("precious\n")
    graph = write_graph(f"""
        version: 1
        nodes:
          - {{id: sine, type: source.sine, config: {{fps: 0, count: 3}}}}
          - {{id: take, type: sink.csv, inputs: {{weights: sine.weights}}, config: {{path: '{path}'}}}}
        """)
    code, _, err = cli("run", graph)
    assert code == 1 and "refusing to overwrite" in err and len(err.strip().splitlines()) == 1
    assert path.read_text() == "precious\n"
    code, _, _ = cli("run", graph, "--set", "take.overwrite=true")
    assert code == 0 and path.read_text().startswith("frame,time,a,b,c\n")


def test_livelinkface_layout_maps_arkit_names_by_name(tmp_path):
    from facegraph.engine import Packet
    path = tmp_path / "MySlate_1_iPhone.csv"
    rng = np.random.default_rng(3)
    frames = [rng.random(52).astype(np.float32) for _ in range(40)]
    items = [Packet(Weights(tuple(ARKIT), v), i, 5.0 + i / 60, "s") for i, v in enumerate(frames)]
    assert run_node("sink.csv", {"path": str(path), "format": "livelinkface", "timecode": "zero"}, items, input_type="Weights").exit_code == 0
    header, rows, seconds = read_like_epic(path)
    assert ",".join(header) == LLF_HEADER
    assert all(r[1] == "61" for r in rows)
    np.testing.assert_allclose(seconds, np.arange(40) / 60, atol=1e-3)
    column = {name: i for i, name in enumerate(header)}
    for name in ("jawLeft", "jawRight", "mouthLeft", "mouthRight", "eyeBlinkLeft", "tongueOut"):
        got = [float(r[column[name[0].upper() + name[1:]]]) for r in rows]
        np.testing.assert_allclose(got, [f[ARKIT.index(name)] for f in frames], atol=1e-6)
    assert all(float(r[column["HeadYaw"]]) == 0.0 for r in rows)


def test_livelinkface_wallclock_timecode_is_time_of_day(tmp_path):
    from datetime import datetime
    path = tmp_path / "t.csv"
    run_node("sink.csv", {"path": str(path), "format": "livelinkface", "fps": 30}, [weights(["jawOpen"], [0.5])], input_type="Weights")
    now = datetime.now()
    _, _, seconds = read_like_epic(path)
    diff = (seconds[0] - (now.hour * 3600 + now.minute * 60 + now.second)) % 86400
    assert min(diff, 86400 - diff) < 120  # the time of day, not a zero-based clock


def test_a_paced_source_s_take_is_whole_frames_apart(tmp_path):
    # sine_to_csv's frame 1 was 00:00:00:01.225: the packets carried the moment the thread woke, not
    # the frame clock. Now every row is a whole frame (.000) of the take's rate, live or offline.
    from facegraph.engine.testing import run_graph

    path, plain = tmp_path / "t.csv", tmp_path / "p.csv"
    for mode in ("offline", "live"):
        for p in (path, plain):
            p.unlink(missing_ok=True)
        run = run_graph({"version": 1, "mode": mode, "nodes": [
            {"id": "sine", "type": "source.sine", "config": {"names": ["jawOpen"], "fps": 60, "count": 12}},
            {"id": "take", "type": "sink.csv", "inputs": {"weights": "sine.weights"},
             "config": {"path": str(path), "format": "livelinkface", "timecode": "zero"}},
            {"id": "plain", "type": "sink.csv", "inputs": {"weights": "sine.weights"}, "config": {"path": str(plain)}}]})
        assert run.exit_code == 0
        codes = [line.split(",")[0] for line in path.read_text().splitlines()[1:]]
        assert codes == [f"00:00:00:{i:02d}.000" for i in range(12)], (mode, codes)
        times = [float(line.split(",")[1]) for line in plain.read_text().splitlines()[1:]]
        np.testing.assert_allclose(times, np.arange(12) / 60, atol=1e-6)


def test_sigint_keeps_every_processed_frame(tmp_path):
    path = tmp_path / "take.csv"
    stats = tmp_path / "stats.json"
    graph = write_graph_file(tmp_path / "g.yaml", [
        {"id": "sine", "type": "source.sine", "config": {"fps": 200, "count": 0}},
        {"id": "take", "type": "sink.csv", "inputs": {"weights": "sine.weights"},
         "config": {"path": str(path), "flush_interval": 60}}])
    proc = start_facegraph("run", graph, "--stats-json", stats)
    deadline = time.monotonic() + 20
    while not path.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)  # let frames accumulate in the (not yet flushed) file buffer
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=20)
    assert proc.returncode == 130, err
    processed = json.loads(stats.read_text())["nodes"]["take"]["in"]
    rows = path.read_text().splitlines()[1:]
    assert processed > 10 and len(rows) == processed
    assert [int(r.split(",")[0]) for r in rows] == list(range(processed))
