"""`facegraph batch`, before any work: the graph checked, the inputs found, every output named.

    plan = make_plan("graphs/video_to_csv.yaml", ["takes/*.mp4"], "results/", ["mesh.threads=1"])
    plan.jobs       # one Job per input still to do; plan.skipped: inputs whose outputs all exist

The graph's file source (the one Source with a config field declared `file="read"`, e.g.
source.video's `path`) is pointed at each input, and every field declared `file="write"`
(sink.csv's and sink.jsonl's `path`) at an output named after the input: `STEM.EXT` for a
graph with one such field, `STEM.NODE.EXT` with several (EXT from the graph's own path).
Both go through the same overrides as `--set`. Every mistake is one FacegraphError line.
"""

from __future__ import annotations

import glob
import logging
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from facegraph.engine.errors import FacegraphError
from facegraph.engine.graph import Graph, build_graph
from facegraph.engine.node import Source
from facegraph.engine.registry import load_registry
from facegraph.engine.spec import apply_overrides, load_spec

log = logging.getLogger("facegraph")

REPORT_NAME = "batch-report.json"   # the report's default name inside --out (batch.py)
WORK_DIR = ".facegraph-batch"   # temporary outputs inside --out (same file system: the final rename is atomic)


@dataclass(frozen=True)
class Job:
    """One input and where its outputs go; plain strings, so it crosses to any worker."""

    input: str                      # absolute path of the input file
    stem: str
    outputs: dict[str, str]         # "node.field" -> output file name inside --out


@dataclass
class Plan:
    graph_file: str
    graph_text: str
    overrides: list[str]            # the user's --set, applied before the batch's own
    source: str                     # "node.field" of the file source
    out: Path
    jobs: list[Job]
    skipped: list[Job]
    reads: dict[str, str] = field(default_factory=dict)   # other "node.field" -> file the graph reads (shipped to Ray)
    store_models: tuple[str, ...] = ()   # model-store entries the nodes use (an empty `store_model` field)

    def job_overrides(self, job: Job, input_path: str, out_dir: str | Path) -> list[str]:
        """--set items that run the graph on `input_path` and write its outputs into `out_dir`."""
        items = list(self.overrides) + [f"{self.source}={input_path}"]
        return items + [f"{target}={Path(out_dir) / name}" for target, name in job.outputs.items()]


def _fields(graph: Graph):
    """(node id, field name, Field) of every config field of the graph's nodes, in graph order."""
    for node_id in graph.order:
        for name, spec in type(graph.nodes[node_id]).config_schema.fields.items():
            yield node_id, name, spec


def store_models(graph: Graph) -> tuple[str, ...]:
    """The model-store entries the graph's nodes load: each field declaring `store_model` left empty."""
    return tuple(dict.fromkeys(spec.store_model for node_id, name, spec in _fields(graph)
                               if spec.store_model and not getattr(graph.nodes[node_id].config, name)))


def file_fields(graph: Graph, kind: str) -> list[tuple[str, str]]:
    """(node id, field) of every config field declared `file=kind` ("read" or "write"), in graph order."""
    return [(node_id, name) for node_id, name, spec in _fields(graph) if spec.file == kind]


def _source(graph: Graph) -> tuple[str, str]:
    sources = [(n, f) for n, f in file_fields(graph, "read") if isinstance(graph.nodes[n], Source)]
    if len(sources) != 1:
        found = ", ".join(f"'{n}' ({graph.spec.node(n).type})" for n, _ in sources) or "none"
        raise FacegraphError(f"{graph.spec.file}: batch needs exactly one file source (source.video, source.image) "
                             f"to point at each input; found {found}")
    return sources[0]


def _output_names(graph: Graph, stem: str) -> dict[str, str]:
    writes = file_fields(graph, "write")
    if not writes:
        raise FacegraphError(f"{graph.spec.file}: batch needs a sink that writes a file (sink.csv, sink.jsonl); "
                             "this graph writes none, so there would be nothing to keep")
    names = {}
    for node_id, name in writes:
        configured = str(getattr(graph.nodes[node_id].config, name) or "")
        ext = Path(configured).suffix or "." + graph.spec.node(node_id).type.rsplit(".", 1)[-1]
        names[f"{node_id}.{name}"] = f"{stem}{ext}" if len(writes) == 1 else f"{stem}.{node_id}{ext}"
    return names


def find_inputs(patterns: list[str]) -> list[Path]:
    """The files the --inputs globs match, sorted, each once; FacegraphError for a pattern that matches none."""
    found: dict[Path, None] = {}
    for pattern in patterns:
        matched = sorted(glob.glob(os.path.expanduser(pattern), recursive=True))
        files = []
        for m in matched:
            if os.path.isdir(m):
                continue
            resolved = Path(m).resolve()
            if resolved in found or resolved in files:   # a link to an input already listed: read once, said so
                log.warning("--inputs: %s is the same file as %s (a link); it is read once", m,
                            next(f for f in (*found, *files) if f == resolved))
            files.append(resolved)
        special = [f for f in files if f.exists() and not f.is_file()]
        if special:   # a FIFO would block the worker that opens it, for good
            raise FacegraphError(f"--inputs {pattern!r}: {special[0]} is a device, FIFO or socket, not a file")
        if not files:
            what = "only folders" if matched else "no file"
            raise FacegraphError(f"--inputs {pattern!r}: matches {what}; expected files such as 'takes/*.mp4'")
        found.update(dict.fromkeys(files))
    return list(found)


def check_out_dir(out: Path) -> None:
    """Create --out and prove a file can be written and renamed there; FacegraphError naming why not."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".facegraph-probe-") as probe:
            probe.write(b"ok")
    except OSError as exc:
        raise FacegraphError(f"--out {out}: cannot write there: {exc.strerror or exc}") from None


def make_plan(graph_file: str, patterns: list[str], out: str | Path, overrides: list[str] | None = None) -> Plan:
    """Check everything a batch needs; raises FacegraphError (or the graph's GraphError) on the first mistake."""
    overrides = list(overrides or [])
    inputs = find_inputs(patterns)
    spec = load_spec(graph_file)
    apply_overrides(spec, overrides)
    spec.mode = "offline"
    registry = load_registry()
    for node in spec.nodes:   # checked on an input, not on the graph's own path: source.image's must exist
        cls = registry.get(node.type)
        if cls is not None and issubclass(cls, Source):
            for name, field_spec in cls.config_schema.fields.items():
                if field_spec.file == "read":
                    node.config[name] = str(inputs[0])
    graph = build_graph(spec, registry)
    source_node, source_field = _source(graph)
    by_stem: dict[str, Path] = {}
    for path in inputs:
        if path.stem in by_stem:
            raise FacegraphError(f"--inputs: {by_stem[path.stem]} and {path} would write the same outputs "
                                 f"('{path.stem}'); rename one or run them in separate batches")
        by_stem[path.stem] = path
    out = Path(out)
    check_out_dir(out)
    shutil.rmtree(out / WORK_DIR, ignore_errors=True)   # a killed batch's unfinished outputs
    jobs, skipped = [], []
    for stem, path in by_stem.items():
        job = Job(str(path), stem, _output_names(graph, stem))
        clash = [name for name in job.outputs.values() if name == REPORT_NAME or name.startswith(WORK_DIR)]
        if clash:   # it would overwrite the batch's own report (or be overwritten by it)
            raise FacegraphError(f"--inputs: {path} would write {clash[0]}, the batch's own report; rename it")
        done = all((out / name).is_file() for name in job.outputs.values())
        (skipped if done else jobs).append(job)
    reads = {f"{n}.{f}": str(getattr(graph.nodes[n].config, f)) for n, f in file_fields(graph, "read")
             if (n, f) != (source_node, source_field) and getattr(graph.nodes[n].config, f)}
    text = Path(graph_file).read_text(encoding="utf-8")   # load_graph read it already: readable, UTF-8, bounded
    return Plan(str(graph_file), text, overrides, f"{source_node}.{source_field}", out, jobs, skipped, reads,
                store_models(graph))
