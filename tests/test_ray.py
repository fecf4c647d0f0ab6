"""Real Ray: a two-node cluster on 127.0.0.1 (`ray start --head` + `ray start --address`), started and
stopped here for the whole module. `facegraph batch --engine ray` equals the local engine, survives a
worker process killed mid-batch, and `rig train --engine ray` builds the local pool's data set.

Without Ray installed these tests skip, unless FACEGRAPH_REQUIRE_RAY is set (.ci/run sets it): then
they fail, so CI never passes by skipping them.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import run_facegraph
from tests.support import REPO, free_port, start_facegraph
from tests.support.batch import DETERMINISTIC, GRAPH, make_clips, outputs, same_takes

OBJECT_STORE = str(80 * 1024 * 1024)   # per node: small, the clips are a few hundred KB


def _require_ray():
    try:
        import ray  # noqa: F401
    except ImportError:
        if os.environ.get("FACEGRAPH_REQUIRE_RAY"):
            pytest.fail("FACEGRAPH_REQUIRE_RAY is set but Ray is not installed: pip install -e '.[ray]'")
        pytest.skip("Ray is not installed (pip install 'facegraph[ray]')")


def _wait_for_nodes(address: str, count: int, timeout: float = 90) -> None:
    code = ("import ray, sys, time, logging\n"
            "ray.init(address=sys.argv[1], logging_level=logging.ERROR, log_to_driver=False)\n"
            "deadline = time.time() + float(sys.argv[3])\n"
            "while sum(n['Alive'] for n in ray.nodes()) < int(sys.argv[2]) and time.time() < deadline:\n"
            "    time.sleep(0.2)\n"
            "sys.exit(0 if sum(n['Alive'] for n in ray.nodes()) >= int(sys.argv[2]) else 1)\n")
    done = subprocess.run([sys.executable, "-c", code, address, str(count), str(timeout)], capture_output=True,
                          text=True, timeout=timeout + 30)
    assert done.returncode == 0, f"the Ray cluster did not reach {count} nodes: {done.stderr[-2000:]}"


@pytest.fixture(scope="module")
def cluster():
    """(address, worker model store): two nodes of 1 CPU each; their processes have an empty FACEGRAPH_HOME,
    so the face model can only reach them through the object store."""
    _require_ray()
    ray_exe = str(Path(sys.executable).with_name("ray"))
    temp = tempfile.mkdtemp(prefix="fgray-")     # short: Ray's socket paths must fit in 107 bytes
    worker_home = Path(temp) / "worker-home"
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0", FACEGRAPH_HOME=str(worker_home))
    port = free_port(socket.SOCK_STREAM)
    address = f"127.0.0.1:{port}"
    common = ["--block", "--node-ip-address=127.0.0.1", "--num-cpus=1", f"--object-store-memory={OBJECT_STORE}",
              "--disable-usage-stats"]
    started = []
    log = open(Path(temp) / "ray-start.log", "w")
    try:
        started.append(subprocess.Popen([ray_exe, "start", "--head", f"--port={port}", "--include-dashboard=false",
                                         f"--temp-dir={temp}/t", *common], env=env, stdout=log, stderr=log,
                                        start_new_session=True))
        deadline = time.monotonic() + 60
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                assert time.monotonic() < deadline and started[0].poll() is None, (Path(temp) / "ray-start.log").read_text()
                time.sleep(0.2)
        started.append(subprocess.Popen([ray_exe, "start", f"--address={address}", *common], env=env, stdout=log,
                                        stderr=log, start_new_session=True))
        _wait_for_nodes(address, 2)
        yield address, worker_home
    finally:
        # `ray start --block` stops what it started on SIGINT within seconds (SIGTERM drains for 30 s);
        # each was started in a session of its own, so its group holds only our cluster's processes
        for process in reversed(started):
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGINT)
        for process in started:
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                pass
            try:   # whatever of the group is left (a SIGINT caught mid start-up): the group is ours alone
                os.killpg(process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            process.wait()
        log.close()
        shutil.rmtree(temp, ignore_errors=True)
        # `ray start` records its head for `--address auto`; a record of our stopped cluster would send
        # a later `auto` to a dead address
        record = Path(tempfile.gettempdir()) / "ray" / "ray_current_cluster"
        if record.is_file() and record.read_text().strip().endswith(f":{port}"):
            record.unlink()


@pytest.fixture(scope="module")
def takes(tmp_path_factory):
    """Six short clips and the local engine's outputs for them."""
    folder = tmp_path_factory.mktemp("ray-takes")
    clips = make_clips(folder / "clips", 6, 10)
    done = run_facegraph("batch", GRAPH, "--inputs", folder / "clips" / "*.avi", "--out", folder / "local",
                         "--workers", "2", "--quiet", *DETERMINISTIC, cwd=REPO, timeout=180)
    assert done.returncode == 0, done.stderr
    local = outputs(folder / "local")
    assert sorted(local) == [f"take{k}.csv" for k in range(6)]
    return clips, local


def _batch(address, clips, out, **kwargs):
    return run_facegraph("batch", GRAPH, "--inputs", clips[0].parent / "*.avi", "--out", out, "--engine", "ray",
                         "--address", address, "--quiet", *DETERMINISTIC, cwd=REPO, timeout=180, **kwargs)


def test_ray_batch_gives_the_local_engines_outputs(cluster, takes, tmp_path):
    address, worker_home = cluster
    clips, local = takes
    done = _batch(address, clips, tmp_path / "out")
    assert done.returncode == 0, done.stderr
    same_takes(outputs(tmp_path / "out"), local)             # all six, to the numbers
    report = json.loads((tmp_path / "out" / "batch-report.json").read_text())
    assert report["engine"] == "ray" and [r["status"] for r in report["inputs"]] == ["done"] * 6
    assert [r["frames"] for r in report["inputs"]] == [10] * 6
    # the workers' own model store got the face model from the driver (they started with none)
    assert (worker_home / "models" / "mediapipe-face-landmarker" / "face_landmarker.task").is_file()


def _kill_one(title: str, run: subprocess.Popen, timeout: float = 120) -> int | None:
    """SIGKILL the first process titled `title` seen while `run` runs (Ray titles a worker by what it runs now:
    ray::<function> or ray::<Actor.method>); its pid, or None when none showed up within `timeout`."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and run.poll() is None:
        listing = subprocess.run(["ps", "-eo", "pid=,args="], capture_output=True, text=True).stdout
        pids = [int(line.split()[0]) for line in listing.splitlines() if line.split()[1:2] == [title]]
        if pids:
            os.kill(pids[0], signal.SIGKILL)
            return pids[0]
        time.sleep(0.02)
    return None


def test_a_worker_killed_mid_batch_is_retried_and_every_output_written_once(cluster, takes, tmp_path):
    address, _ = cluster
    clips, local = takes
    batch = start_facegraph("batch", GRAPH, "--inputs", clips[0].parent / "*.avi", "--out", tmp_path / "out",
                            "--engine", "ray", "--address", address, "--quiet", *DETERMINISTIC, cwd=REPO)
    killed = _kill_one("ray::_ray_task", batch)           # a worker running a batch task
    _, err = batch.communicate(timeout=180)
    assert killed is not None, "no Ray task was seen running to kill"
    assert batch.returncode == 0, err
    same_takes(outputs(tmp_path / "out"), local)             # complete
    report = json.loads((tmp_path / "out" / "batch-report.json").read_text())
    assert sorted(os.path.basename(r["input"]) for r in report["inputs"]) == [c.name for c in clips]   # once each
    assert all(r["status"] == "done" for r in report["inputs"])
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted([*local, "batch-report.json"])


def test_ray_batch_of_stills_with_a_mapper_the_graph_reads(cluster, tmp_path):
    """source.image inputs and mapper.mlp's model (declared file="read": shipped through the object store,
    named relative to the driver's folder, which is not the workers')."""
    import cv2

    address, _ = cluster
    stills = tmp_path / "stills"
    stills.mkdir()
    face = cv2.imread(str(REPO / "graphs" / "media" / "astronaut.jpg"))
    cv2.imwrite(str(stills / "a.png"), face)
    cv2.imwrite(str(stills / "b.png"), cv2.flip(face, 1))
    shutil.copy(REPO / "graphs" / "rigs" / "facs50" / "mapper.onnx", tmp_path / "my_mapper.onnx")
    graph = REPO / "graphs" / "stills_to_rig.yaml"
    common = ["batch", graph, "--inputs", stills / "*.png", "--set", "rig.model=my_mapper.onnx", "--quiet"]
    local = run_facegraph(*common, "--out", tmp_path / "local", cwd=tmp_path, timeout=120)
    assert local.returncode == 0, local.stderr
    ray = run_facegraph(*common, "--out", tmp_path / "ray", "--engine", "ray", "--address", address, cwd=tmp_path,
                        timeout=180)
    assert ray.returncode == 0, ray.stderr

    def weights(folder):   # the values of each line; `t` is the reading process's clock
        return {name: [json.loads(line)["value"] for line in data.decode().splitlines()]
                for name, data in outputs(folder).items()}

    assert sorted(weights(tmp_path / "ray")) == ["a.jsonl", "b.jsonl"]
    assert weights(tmp_path / "ray") == weights(tmp_path / "local")


RIG = REPO / "graphs" / "rigs" / "facs50" / "rig.yaml"
# the data set is what is compared: the shortest training after it (one epoch of the plain MLP)
TRAIN = ["rig", "train", RIG, "--samples", "200", "--mapper", "mlp", "--epochs", "1", "--quiet"]


@pytest.fixture(scope="module")
def local_data(tmp_path_factory):
    folder = tmp_path_factory.mktemp("train-local")
    done = run_facegraph(*TRAIN, "--out", folder / "m.onnx", "--save-data", folder / "data.npz", cwd=REPO, timeout=240)
    assert done.returncode == 0, done.stderr
    return folder / "data.npz"


def _same_data(local: Path, ray: Path) -> None:
    with np.load(local) as a, np.load(ray) as b:
        assert len(a["weights"]) > 150
        for key in ("weights", "features", "views"):
            assert a[key].tobytes() == b[key].tobytes(), key      # bit for bit, in sample order
        assert json.loads(str(b["meta"]))["engine"] == "ray"


def test_rig_train_on_ray_builds_the_local_data_set(cluster, local_data, tmp_path):
    address, _ = cluster
    ray = run_facegraph(*TRAIN, "--out", tmp_path / "m.onnx", "--save-data", tmp_path / "r.npz",
                        "--engine", "ray", "--address", address, cwd=REPO, timeout=240)
    assert ray.returncode == 0, ray.stderr
    _same_data(local_data, tmp_path / "r.npz")


def test_a_render_actor_killed_mid_data_set_is_replaced_and_the_data_set_unchanged(cluster, local_data, tmp_path):
    address, _ = cluster
    train = start_facegraph(*TRAIN, "--out", tmp_path / "m.onnx", "--save-data", tmp_path / "r.npz",
                            "--engine", "ray", "--address", address, cwd=REPO)
    killed = _kill_one("ray::RenderActor.render", train)   # an actor inside a chunk
    _, err = train.communicate(timeout=240)
    assert killed is not None, "no render actor was seen rendering to kill"
    assert train.returncode == 0, err
    _same_data(local_data, tmp_path / "r.npz")


def test_no_address_starts_a_cluster_of_this_run_only(takes, tmp_path):
    _require_ray()
    clips, local = takes
    done = run_facegraph("batch", GRAPH, "--inputs", clips[0], "--out", tmp_path / "out", "--engine", "ray",
                         "--workers", "1", "--quiet", *DETERMINISTIC, cwd=REPO, timeout=180,
                         env={"RAY_ADDRESS": ""})   # not a cluster of the environment's either
    assert done.returncode == 0, done.stderr
    same_takes(outputs(tmp_path / "out"), {"take0.csv": local["take0.csv"]})


def test_an_address_where_no_cluster_answers_is_one_line(tmp_path, cli, takes, monkeypatch):
    _require_ray()
    clips, _ = takes
    port = free_port(socket.SOCK_STREAM)   # nothing listens there
    code, out, err = cli("batch", GRAPH, "--inputs", clips[0], "--out", tmp_path / "o", "--engine", "ray",
                         "--address", f"127.0.0.1:{port}")
    assert (code, out, err) == (1, "", f"facegraph: --address 127.0.0.1:{port}: no Ray cluster answers there "
                                       "(Connection refused)\n")
    assert not (tmp_path / "o").exists()
    monkeypatch.setenv("RAY_ADDRESS", f"127.0.0.1:{port}")   # what `auto` finds first
    code, _, err = cli("batch", GRAPH, "--inputs", clips[0], "--out", tmp_path / "o", "--engine", "ray",
                       "--address", "auto")
    assert code == 1    # Ray names this machine by its own IP, not 127.0.0.1
    assert re.fullmatch(rf"facegraph: --address auto: [0-9.]+:{port} \(\$RAY_ADDRESS, or the cluster `ray start` "
                        r"last ran here\) is gone: no Ray cluster answers there \(Connection refused\)\n", err), err
    code, _, err = cli("rig", "train", REPO / "graphs" / "rigs" / "facs50" / "rig.yaml", "--out", tmp_path / "m.onnx",
                       "--engine", "ray", "--address", f"127.0.0.1:{port}")
    assert (code, err) == (1, f"facegraph: --address 127.0.0.1:{port}: no Ray cluster answers there "
                              "(Connection refused)\n")
