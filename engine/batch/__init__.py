"""`facegraph batch`: a graph once per input file, on the local process pool or on Ray, resumable.

    plan = make_plan(graph, ["takes/*.mp4"], "results/")      # engine/batch/plan.py: every check first
    report = run_batch(plan, engine="local", workers=2)        # rows per input; outputs under results/

Outputs appear under their final names only when the input's graph finished: they are written
under `--out/.facegraph-batch/` and renamed, so a killed batch never leaves a half file that
looks finished, and the next run skips every input whose outputs all exist. A failing input is
its report row (status failed, error) and the others go on. The report (per input: frames,
seconds, status, error, outputs) is JSON, written the same way.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from facegraph.engine.batch.plan import REPORT_NAME, WORK_DIR, Job, Plan
from facegraph.engine.progress import Progress

ENGINES = ("local", "ray")


def _finish(plan: Plan, job: Job, row: dict, produced: dict) -> dict:
    """Move (local: paths) or write (ray: bytes) the outputs to their final names; the report row."""
    row = {"input": job.input, **row, "outputs": []}
    if row["status"] == "done":
        missing = [name for name in job.outputs.values() if name not in produced
                   or (isinstance(produced[name], Path) and not produced[name].is_file())]
        if missing:
            row.update(status="failed", error=f"the graph finished without writing {', '.join(missing)}")
    if row["status"] == "done":
        staging = plan.out / WORK_DIR / job.stem   # the local engine's work folder; the ray engine's staging
        staging.mkdir(parents=True, exist_ok=True)
        for name, value in produced.items():
            if isinstance(value, bytes):
                (staging / name).write_bytes(value)
                value = staging / name
            os.replace(value, plan.out / name)   # same file system: atomic, never a half file under the final name
            row["outputs"].append(name)
    shutil.rmtree(plan.out / WORK_DIR / job.stem, ignore_errors=True)   # stems are unique in a batch
    return row


def _previous_rows(report: Path) -> dict[str, dict]:
    """Rows of an earlier run's report by input (so skipped inputs keep their frames); {} when unreadable."""
    try:
        rows = json.loads(report.read_text(encoding="utf-8")).get("inputs", [])
        return {r["input"]: r for r in rows if isinstance(r, dict) and "input" in r}
    except (OSError, ValueError, AttributeError):
        return {}


def _write_json(path: Path, data: dict) -> None:
    partial = path.with_name(f".{path.name}.partial")
    partial.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    os.replace(partial, path)


def _run_jobs(plan: Plan, engine: str, workers: int | None, address: str | None, rows: list, shown: Progress,
              started: float, stream) -> int:
    """Run the plan's jobs on the engine, appending a row per input; returns the frames done."""
    frames = 0
    if plan.jobs:
        if engine == "ray":
            from facegraph.engine.batch.ray import ray_results
            results = ray_results(plan, plan.jobs, workers, address)
        else:
            from facegraph.engine.batch.local import local_results
            results = local_results(plan, plan.jobs, workers or os.cpu_count() or 1)
        for done, (job, row, produced) in enumerate(results, 1):
            row = _finish(plan, job, row, produced)
            rows.append(row)
            frames += row["frames"]
            if row["status"] == "failed":
                shown.clear()
                print(f"facegraph: {job.input}: {row['error']}", file=stream)
            elapsed = time.monotonic() - started
            shown.update(done, f"{frames} frames, {frames / elapsed if elapsed > 0 else 0:.1f} frames/s")
    return frames


def run_batch(plan: Plan, engine: str = "local", workers: int | None = None, address: str | None = None,
              report: str | Path | None = None, progress: bool = True, stream=None) -> dict:
    """Run every job of the plan; returns the report (also written to `report`, default --out/batch-report.json)."""
    stream = stream or sys.stderr
    report_path = Path(report) if report else plan.out / REPORT_NAME
    earlier = _previous_rows(report_path)
    rows = [{**earlier.get(job.input, {}), "input": job.input, "status": "skipped", "error": None,
             "outputs": sorted(job.outputs.values())} for job in plan.skipped]
    for row in rows:
        row.setdefault("frames", 0)
        row.setdefault("seconds", 0.0)
    started = time.monotonic()
    shown = Progress("inputs", len(plan.jobs), enabled=progress and bool(plan.jobs), stream=stream, every=5.0)
    # a graph's own INFO lines ("read 180 frames", "wrote 180 rows") times a thousand inputs drown the
    # progress line; warnings and errors still show (the pool's and Ray's workers log warnings only)
    logger = logging.getLogger("facegraph")
    level = logger.level
    if not logger.isEnabledFor(logging.DEBUG):
        logger.setLevel(logging.WARNING)
    try:
        frames = _run_jobs(plan, engine, workers, address, rows, shown, started, stream)
    finally:
        logger.setLevel(level)
    shutil.rmtree(plan.out / WORK_DIR, ignore_errors=True)
    seconds = time.monotonic() - started
    order = {job.input: i for i, job in enumerate(plan.skipped + plan.jobs)}
    rows.sort(key=lambda r: order.get(r["input"], 0))
    counts = {s: sum(r["status"] == s for r in rows) for s in ("done", "skipped", "failed")}
    data = {"graph": plan.graph_file, "engine": engine, "address": address, "workers": workers,
            "finished_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "seconds": round(seconds, 3), "frames": frames,
            "frames_per_s": round(frames / seconds, 2) if seconds > 0 and frames else 0.0,
            **counts, "inputs": rows}
    _write_json(report_path, data)
    shown.finish(quiet_if_unshown=True)
    print(f"batch: {len(rows)} inputs: {counts['done']} done, {counts['skipped']} skipped (finished earlier), "
          f"{counts['failed']} failed; {frames} frames in {seconds:.1f} s ({data['frames_per_s']} frames/s); "
          f"report {report_path}", file=stream)
    data["report_file"] = str(report_path)
    return data
