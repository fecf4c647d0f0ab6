"""`facegraph batch` on the local engine: outputs per input, report, resuming, a killed batch, bad input."""

import json
import os
import signal
import sys
import time

import pytest

from tests.conftest import run_facegraph
from tests.support import REPO, start_facegraph
from tests.support.batch import DETERMINISTIC, GRAPH, make_clips, outputs


@pytest.fixture(scope="module")
def clips(tmp_path_factory):
    return make_clips(tmp_path_factory.mktemp("clips"), 3, 6)


@pytest.fixture
def batch_graph(write_graph):
    """Write a graph for batch: `src` (the source.video batch points at each input), then `nodes` (YAML flow maps)."""

    def write(*nodes: str, name: str = "graph.yaml"):
        listed = "".join(f"  - {node}\n" for node in ("{id: src, type: source.video, config: {path: x.avi}}", *nodes))
        return write_graph(f"version: 1\nnodes:\n{listed}", name)

    return write


def test_batch_writes_one_take_per_input_like_run_and_a_report(clips, tmp_path):
    bad = clips[0].parent / "broken.avi"
    bad.write_text("not a video")
    try:
        done = run_facegraph("batch", GRAPH, "--inputs", str(clips[0].parent / "*.avi"), "--out", tmp_path / "out",
                             "--workers", "2", *DETERMINISTIC, cwd=REPO, timeout=120)
    finally:
        bad.unlink()
    assert done.returncode == 1, done.stderr            # one input failed
    # the bad file is named once on stderr and in its row; the other inputs went on
    assert "broken.avi" in done.stderr and "OpenCV cannot open" in done.stderr and "Traceback" not in done.stderr
    assert "4 inputs: 3 done, 0 skipped (finished earlier), 1 failed; 18 frames" in done.stderr
    report = json.loads((tmp_path / "out" / "batch-report.json").read_text())
    rows = {os.path.basename(r["input"]): r for r in report["inputs"]}
    assert rows["broken.avi"]["status"] == "failed" and "OpenCV cannot open" in rows["broken.avi"]["error"]
    assert [rows[c.name]["frames"] for c in clips] == [6, 6, 6]
    assert all(rows[c.name]["status"] == "done" and rows[c.name]["outputs"] == [f"{c.stem}.csv"] for c in clips)
    assert report["frames"] == 18 and report["failed"] == 1 and report["done"] == 3
    # each take equals what `facegraph run` writes for that clip with the same --set
    single = tmp_path / "single.csv"
    run = run_facegraph("run", GRAPH, "--set", f"src.path={clips[1]}", "--set", f"take.path={single}",
                        *DETERMINISTIC, "--quiet", cwd=REPO)
    assert run.returncode == 0, run.stderr
    assert outputs(tmp_path / "out") == {f"{c.stem}.csv": (tmp_path / "out" / f"{c.stem}.csv").read_bytes()
                                         for c in clips}
    assert (tmp_path / "out" / "take1.csv").read_bytes() == single.read_bytes()
    assert not (tmp_path / "out" / ".facegraph-batch").exists()


def test_a_second_run_skips_finished_inputs_and_redoes_a_missing_one(clips, tmp_path, cli):
    out = tmp_path / "out"
    args = ("batch", GRAPH, "--inputs", str(clips[0].parent / "*.avi"), "--out", out, "--workers", "1",
            *DETERMINISTIC, "--quiet")
    code, _, err = cli(*args)
    assert code == 0, err
    first = outputs(out)
    (out / "take2.csv").unlink()
    code, _, err = cli(*args)
    assert code == 0, err
    assert "3 inputs: 1 done, 2 skipped (finished earlier), 0 failed; 6 frames" in err
    assert outputs(out) == first
    rows = json.loads((out / "batch-report.json").read_text())["inputs"]
    assert [(r["status"], r["frames"]) for r in rows] == [("skipped", 6), ("skipped", 6), ("done", 6)]


def test_a_killed_batch_leaves_no_half_take_under_a_final_name(tmp_path):
    long_clip = make_clips(tmp_path / "long", 1, 240)[0]
    out = tmp_path / "out"
    # flush_interval 0: the take's rows reach the temporary file as they are written
    batch = start_facegraph("batch", GRAPH, "--inputs", long_clip, "--out", out, "--workers", "1",
                            "--set", "take.flush_interval=0", *DETERMINISTIC, "--quiet", cwd=REPO)
    partial = out / ".facegraph-batch" / "take0" / "take0.csv"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not partial.is_file() or partial.read_text().count("\n") < 5):
        assert batch.poll() is None, batch.communicate()
        time.sleep(0.05)
    batch.send_signal(signal.SIGKILL)
    batch.wait()
    assert partial.read_text().count("\n") >= 5           # it was mid-take when killed
    assert not (out / "take0.csv").exists()                  # nothing under the final name
    done = run_facegraph("batch", GRAPH, "--inputs", long_clip, "--out", out, "--workers", "1", *DETERMINISTIC,
                         "--quiet", cwd=REPO, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "1 done, 0 skipped" in done.stderr
    assert (out / "take0.csv").read_text().count("\n") == 241   # header + every frame
    assert not (out / ".facegraph-batch").exists()


def test_two_file_sinks_name_outputs_by_node(clips, tmp_path, batch_graph, cli):
    graph = batch_graph("{id: mesh, type: landmarks.facemesh, inputs: {frame: src.frame}}",
                        "{id: expr, type: regressor.blendshapes, inputs: {landmarks: mesh.landmarks}}",
                        "{id: rig, type: mapper.rename, inputs: {expression: expr.expression}, config: {preset: arkit}}",
                        "{id: take, type: sink.csv, inputs: {weights: rig.weights}, config: {path: take.csv}}",
                        "{id: log, type: sink.jsonl, inputs: {in: expr.expression}}")
    code, _, err = cli("batch", graph, "--inputs", clips[0], "--out", tmp_path / "out", "--quiet")
    assert code == 0, err
    assert sorted(outputs(tmp_path / "out")) == ["take0.log.jsonl", "take0.take.csv"]
    assert (tmp_path / "out" / "take0.log.jsonl").read_text().count("\n") == 6


@pytest.mark.parametrize("make_args, message", [
    (lambda d, c: ["--inputs", str(d / "nothing-*.avi"), "--out", d / "o"],
     "--inputs '{d}/nothing-*.avi': matches no file; expected files such as 'takes/*.mp4'"),
    (lambda d, c: ["--inputs", str(c), "--out", d / "file.txt" / "o"],
     "--out {d}/file.txt/o: cannot write there: Not a directory"),
    (lambda d, c: ["--inputs", str(c), "--out", d / "o", "--workers", "0"], "--workers: expected at least 1, found 0"),
    (lambda d, c: ["--inputs", str(c), "--out", d / "o", "--report", d / "nowhere" / "r.json"],
     "--report {d}/nowhere/r.json: cannot write there (no such folder, or not writable)"),
    (lambda d, c: ["--inputs", str(c), "--out", d / "o", "--address", "auto"], "--address: only with --engine ray"),
])
def test_bad_batch_arguments_are_one_line_before_any_work(clips, tmp_path, cli, make_args, message):
    (tmp_path / "file.txt").write_text("x")
    code, out, err = cli("batch", GRAPH, *make_args(tmp_path, clips[0]))
    assert (code, out) == (1, "")
    assert err == f"facegraph: {message.format(d=tmp_path)}\n"
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_graphs_batch_cannot_drive_are_refused_by_name(tmp_path, write_graph, batch_graph, cli, clips):
    no_sink = batch_graph("{id: out, type: sink.null, inputs: {in: src.frame}}", name="no_sink.yaml")
    code, _, err = cli("batch", no_sink, "--inputs", clips[0], "--out", tmp_path / "o")
    assert code == 1 and err == (f"facegraph: {no_sink}: batch needs a sink that writes a file (sink.csv, sink.jsonl); "
                                 "this graph writes none, so there would be nothing to keep\n")
    no_source = write_graph("""
        version: 1
        nodes:
          - {id: sine, type: source.sine}
          - {id: out, type: sink.jsonl, inputs: {in: sine.weights}}
        """, "no_source.yaml")
    code, _, err = cli("batch", no_source, "--inputs", clips[0], "--out", tmp_path / "o")
    assert code == 1 and err == (f"facegraph: {no_source}: batch needs exactly one file source (source.video, "
                                 "source.image) to point at each input; found none\n")
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "take0.avi").write_bytes(clips[0].read_bytes())
    code, _, err = cli("batch", GRAPH, "--inputs", clips[0], "--inputs", tmp_path / "a" / "*.avi", "--out", tmp_path / "o")
    assert code == 1 and "would write the same outputs ('take0'); rename one" in err


def test_engine_ray_without_ray_names_the_extra(monkeypatch, cli, clips, tmp_path):
    monkeypatch.setitem(sys.modules, "ray", None)   # `import ray` raises ImportError, as without the extra
    code, _, err = cli("batch", GRAPH, "--inputs", clips[0], "--out", tmp_path / "o", "--engine", "ray")
    assert code == 1
    assert err == ("facegraph: --engine ray needs Ray, which is not installed; install the extra: "
                   "pip install 'facegraph[ray]'\n")
    assert not (tmp_path / "o").exists()


def test_input_names_that_would_hit_the_report_or_hide_as_links_are_said(clips, tmp_path, cli, batch_graph, caplog):
    """`batch-report.mp4` writing batch-report.json overwrote the report; a link to an input was dropped unsaid."""
    import logging
    import shutil

    graph = batch_graph("{id: log, type: sink.jsonl, inputs: {in: src.frame}, config: {path: frames.json}}")
    named = tmp_path / "in"
    named.mkdir()
    shutil.copy(clips[0], named / "batch-report.avi")
    code, _, err = cli("batch", graph, "--inputs", named / "*.avi", "--out", tmp_path / "out", "--quiet")
    assert code == 1 and "would write batch-report.json, the batch's own report" in err

    linked = tmp_path / "linked"
    linked.mkdir()
    shutil.copy(clips[0], linked / "a.avi")
    os.symlink(linked / "a.avi", linked / "b.avi")
    from facegraph.engine.batch.plan import find_inputs

    with caplog.at_level(logging.WARNING, "facegraph"):
        assert len(find_inputs([str(linked / "*.avi")])) == 1
    assert any("b.avi is the same file as" in r.getMessage() and "read once" in r.getMessage() for r in caplog.records)


def test_an_input_with_a_hash_in_its_name_is_read_as_named(tmp_path, cli):
    import shutil

    from tests.support.batch import make_clips as clips_in

    source = clips_in(tmp_path / "made", 1, 4)[0]
    takes = tmp_path / "takes"
    takes.mkdir()
    shutil.copy(source, takes / "take #1.avi")
    code, _, err = cli("batch", GRAPH, "--inputs", takes / "*.avi", "--out", tmp_path / "out", "--quiet")
    assert code == 0, err
    assert any(p.name.startswith("take #1") for p in (tmp_path / "out").iterdir())


@pytest.mark.skipif(os.name != "posix", reason="POSIX signals")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_a_batch_stopped_by_a_signal_leaves_no_worker_running_and_no_traceback(tmp_path, sig):
    """SIGTERM printed a traceback; after either, the pool's workers ran their takes on and died on a broken pipe."""
    clips = make_clips(tmp_path / "long", 2, 600)
    out = tmp_path / "out"
    batch = start_facegraph("batch", GRAPH, "--inputs", tmp_path / "long" / "*", "--out", out, "--workers", "2",
                            "--set", "take.flush_interval=0", *DETERMINISTIC, "--quiet", cwd=REPO)
    deadline = time.monotonic() + 60
    partial = [out / ".facegraph-batch" / f"take{i}" / f"take{i}.csv" for i in range(2)]
    while time.monotonic() < deadline and not all(p.is_file() and p.read_text().count("\n") > 3 for p in partial):
        assert batch.poll() is None, batch.communicate()
        time.sleep(0.05)
    batch.send_signal(sig)
    _, err = batch.communicate(timeout=30)
    assert "Traceback" not in err, err
    if sig == signal.SIGTERM:
        assert batch.returncode == 143 and "batch stopped by SIGTERM" in err
    sizes = [p.stat().st_size for p in partial]
    time.sleep(2.0)   # a worker still running would go on writing its take
    assert [p.stat().st_size for p in partial] == sizes
    assert len(clips) == 2


def test_a_plan_names_the_store_models_its_nodes_load(clips, tmp_path, batch_graph):
    """What a Ray batch ships: the model an empty `model` field stands for, once, and nothing for a given file."""
    from facegraph.engine.batch.plan import make_plan
    from facegraph.plugins.face.mediapipe.bundle import MODEL_NAME

    inputs = [str(clips[0].parent / "*.avi")]
    face = batch_graph("{id: mesh, type: landmarks.facemesh, inputs: {frame: src.frame}}",
                       "{id: expr, type: regressor.blendshapes, inputs: {landmarks: mesh.landmarks}}",
                       "{id: out, type: sink.jsonl, inputs: {in: expr.expression}, config: {path: o.jsonl}}")
    assert make_plan(face, inputs, tmp_path / "a", []).store_models == (MODEL_NAME,)
    task = tmp_path / "mine.task"
    task.write_bytes(b"a bundle of the user's")
    given = make_plan(face, inputs, tmp_path / "b", [f"mesh.model={task}", f"expr.model={task}"])
    assert given.store_models == () and str(task) in given.reads.values()
    plain = batch_graph("{id: out, type: sink.jsonl, inputs: {in: src.frame}, config: {path: o.jsonl}}", name="p.yaml")
    assert make_plan(plain, inputs, tmp_path / "c", []).store_models == ()
