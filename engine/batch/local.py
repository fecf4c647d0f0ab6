"""The local engine of `facegraph batch`: one input per task on a pool of `workers` processes.

Each task runs the graph with its outputs in a private folder under `--out/.facegraph-batch/`
(the same file system, so the driver's final rename is atomic) and reports the paths it wrote.
One worker runs the inputs in this process; more use a spawn pool (not fork: the parent may
hold threads, a test runner's or onnxruntime's, that fork would copy mid-lock).
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from collections.abc import Iterator
from pathlib import Path

from facegraph.engine.batch.job import run_job
from facegraph.engine.batch.plan import WORK_DIR, Job, Plan


def _watch_parent() -> None:
    """A pool worker ends when the batch process dies (SIGKILL leaves no one to stop it): without this the
    workers ran their takes on to the end and then died with a BrokenPipeError traceback."""
    if os.name != "posix":
        return
    parent = os.getppid()

    def watch():
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="fg-batch-parent", daemon=True).start()


def _task(args: tuple) -> tuple[Job, dict, dict]:
    graph_text, graph_file, overrides, source_node, job, work = args
    row = run_job(graph_text, graph_file, overrides, source_node)
    produced = {name: Path(work) / name for name in job.outputs.values()} if row["status"] == "done" else {}
    return job, row, produced


def local_results(plan: Plan, jobs: list[Job], workers: int) -> Iterator[tuple[Job, dict, dict]]:
    """(job, row, {output name: temporary path}) per input, in completion order."""
    tasks = []
    for job in jobs:
        work = plan.out / WORK_DIR / job.stem   # stems are unique in a batch (batch_plan.py)
        work.mkdir(parents=True, exist_ok=True)
        tasks.append((plan.graph_text, plan.graph_file, plan.job_overrides(job, job.input, work),
                      plan.source.split(".")[0], job, str(work)))
    if workers == 1 or len(tasks) == 1:
        yield from map(_task, tasks)
        return
    with multiprocessing.get_context("spawn").Pool(min(workers, len(tasks)), _watch_parent) as pool:
        yield from pool.imap_unordered(_task, tasks)
