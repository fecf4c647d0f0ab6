"""The Ray engine of `facegraph batch`: one Ray task per input, nothing shared but Ray's object store.

The driver reads each input and sends its bytes with the task; the graph's text, the other
files it reads (`file="read"` fields: a mapper, a .task bundle) and the model-store entries its
nodes use (fields declaring `store_model`, left empty) go once into the object store. A task writes them into its own temporary folder on
whatever node runs it, runs the graph there and returns the output files' bytes; the driver
writes them under --out. So no node needs the driver's file system, only the same facegraph
install. A task whose worker process dies is retried by Ray (`max_retries`); only the driver
writes outputs, so a retried input is written once.
"""

from __future__ import annotations

import tempfile
from collections.abc import Iterator
from pathlib import Path

from facegraph.engine import models
from facegraph.engine.batch.job import run_job
from facegraph.engine.batch.plan import Job, Plan
from facegraph.engine.errors import FacegraphError
from facegraph.engine.files import read_limited
from facegraph.engine.batch.ray_support import connect

MAX_INPUT = 8 * 1024 ** 3     # one input travels whole through the object store
MAX_SHIPPED = 1024 ** 3       # the graph's other files together
RETRIES = 3                   # attempts after a worker process or node dies


def _shipped_files(plan: Plan) -> dict[str, tuple[str, bytes]]:
    """{"node.field": (file name, bytes)} of the files the graph reads besides its inputs."""
    files, total = {}, 0
    for target, path in plan.reads.items():
        try:
            data = read_limited(path, MAX_SHIPPED, "file to ship to Ray workers")
        except OSError as exc:
            raise FacegraphError(f"{plan.graph_file}: node '{target.split('.')[0]}' config "
                                 f"'{target.split('.')[1]}': cannot read {path} to ship it to the workers: "
                                 f"{exc.strerror or exc}") from None
        total += len(data)
        files[target] = (Path(path).name, data)
    if total > MAX_SHIPPED:
        raise FacegraphError(f"{plan.graph_file}: the files the graph reads add up to {total:,} bytes, over the "
                             f"{MAX_SHIPPED:,}-byte limit for shipping them to Ray workers")
    return files


def store_model_bytes(names) -> dict[str, bytes]:
    """{name: bytes} of the model-store entries installed here (a worker without one installs these bytes)."""
    return {name: models.model_path(name).read_bytes() for name in names if models.status(name) == "ok"}


def install_shipped_models(shipped: dict[str, bytes], folder: Path) -> None:
    """Put the driver's store models into this node's model store unless it has verified ones."""
    for name, data in shipped.items():
        if models.status(name) == "ok":
            continue
        path = folder / models.spec(name).filename
        path.write_bytes(data)
        models.install(name, from_path=path)   # sha256-checked, atomic


def _ray_task(shared: dict, job: Job, data: bytes) -> tuple[dict, dict[str, bytes]]:
    """On a worker: the input and the graph's files into a temporary folder, the graph, the outputs' bytes."""
    with tempfile.TemporaryDirectory(prefix="facegraph-batch-") as tmp:
        root = Path(tmp)
        install_shipped_models(shared["models"], root)
        source = root / "in" / Path(job.input).name
        source.parent.mkdir()
        source.write_bytes(data)
        overrides = list(shared["overrides"]) + [f"{shared['source']}={source}"]
        for index, (target, (name, content)) in enumerate(shared["files"].items()):
            path = root / "files" / str(index) / name
            path.parent.mkdir(parents=True)
            path.write_bytes(content)
            overrides.append(f"{target}={path}")
        out = root / "out"
        out.mkdir()
        overrides += [f"{target}={out / name}" for target, name in job.outputs.items()]
        row = run_job(shared["graph_text"], shared["graph_file"], overrides, shared["source"].split(".")[0])
        if row["error"]:   # name the user's file, not this node's temporary copy
            row["error"] = row["error"].replace(str(source), job.input)
        produced = {}
        if row["status"] == "done":
            produced = {name: (out / name).read_bytes() for name in job.outputs.values() if (out / name).is_file()}
        return row, produced


def ray_results(plan: Plan, jobs: list[Job], workers: int | None, address: str | None) -> Iterator[tuple[Job, dict, dict]]:
    """(job, row, {output name: bytes}) per input, in completion order; `workers` tasks in flight at most."""
    files = _shipped_files(plan)        # a missing file is one line before connecting
    ray = connect(address, num_cpus=workers)
    try:
        shared = ray.put({"graph_text": plan.graph_text, "graph_file": plan.graph_file, "overrides": plan.overrides,
                          "source": plan.source, "files": files, "models": store_model_bytes(plan.store_models)})
        task = ray.remote(num_cpus=1, max_retries=RETRIES)(_ray_task)
        pending: dict = {}
        queue = iter(jobs)

        def submit() -> list[tuple[Job, dict, dict]]:
            """Start the next input; an input the driver cannot read is its row at once."""
            unreadable = []
            for job in queue:
                try:
                    data = read_limited(job.input, MAX_INPUT, "batch input")
                except OSError as exc:
                    unreadable.append((job, {"status": "failed", "frames": 0, "seconds": 0.0,
                                             "error": f"cannot read {job.input}: {exc.strerror or exc}"}, {}))
                    continue
                pending[task.remote(shared, job, data)] = job
                break
            return unreadable

        if workers is None:   # the cluster's CPUs: one task each
            workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        for _ in range(workers):
            yield from submit()
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            job = pending.pop(ready[0])
            try:
                row, produced = ray.get(ready[0])
            except ray.exceptions.RayError as exc:   # retries used up: a node lost for good, a task that crashes
                text = str(exc).strip().splitlines()
                row, produced = {"status": "failed", "frames": 0, "seconds": 0.0,
                                 "error": f"Ray: {type(exc).__name__}: {text[0] if text else ''}"}, {}
            yield job, row, produced
            yield from submit()
    finally:
        ray.shutdown()
