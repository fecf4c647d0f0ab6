"""`facegraph batch GRAPH --inputs GLOB --out DIR`: the graph once per input, locally or on Ray (engine/batch/__init__.py)."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading

from facegraph.engine.cli.commands import Command


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the `batch` subcommand on the main parser's subparsers."""
    parser = sub.add_parser("batch", help="run a graph once per input file (many takes), locally or on Ray")
    parser.add_argument("graph", help="graph YAML file with one file source and file sinks")
    parser.add_argument("--inputs", action="append", required=True, metavar="GLOB",
                        help="input files, e.g. 'takes/*.mp4' (quote it; ** recurses; repeatable)")
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="output folder: STEM.EXT per input (STEM.NODE.EXT with several file sinks)")
    parser.add_argument("--engine", choices=("local", "ray"), default="local",
                        help="local: a process pool on this machine (default); ray: Ray tasks")
    parser.add_argument("--address", metavar="ADDR", default=None,
                        help="--engine ray: auto (the cluster `ray start` runs here), HOST:PORT or ray://HOST:PORT; "
                             "none starts a local cluster")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="inputs at once (default: this machine's cores; on Ray the cluster's CPUs)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="NODE.KEY=VALUE",
                        help="override a node's config value for every input (repeatable)")
    parser.add_argument("--report", metavar="FILE", help="JSON report (default: DIR/batch-report.json)")
    parser.add_argument("--quiet", action="store_true", help="no progress line")


def run(args: argparse.Namespace) -> int:
    """Exit 0 when every input is done or skipped, 1 when any failed (each named on stderr and in the report)."""
    from facegraph.engine.batch import run_batch
    from facegraph.engine.batch.plan import make_plan
    from facegraph.engine.errors import FacegraphError

    if args.workers is not None and args.workers < 1:
        raise FacegraphError(f"--workers: expected at least 1, found {args.workers}")
    if args.address and args.engine != "ray":
        raise FacegraphError("--address: only with --engine ray")
    if args.engine == "ray":
        from facegraph.engine.batch.ray_support import precheck
        precheck(args.address)   # a missing extra, an address where nothing answers: one line before any work
    if args.report:   # checked now: the report is written after the last input
        folder = os.path.dirname(os.path.abspath(args.report))
        if not os.path.isdir(folder) or not os.access(folder, os.W_OK):
            raise FacegraphError(f"--report {args.report}: cannot write there (no such folder, or not writable)")
    plan = make_plan(args.graph, args.inputs, args.out, args.overrides)
    previous = _stop_on_sigterm()
    try:
        report = run_batch(plan, args.engine, args.workers, args.address, args.report, progress=not args.quiet,
                           stream=sys.stderr)
    except (KeyboardInterrupt, _Terminated) as exc:   # the pool is terminated on the way out (its `with`)
        signame = "SIGTERM" if isinstance(exc, _Terminated) else "Ctrl-C"
        print(f"facegraph: batch stopped by {signame}: finished takes are in {plan.out}; the same command "
              "resumes with the rest", file=sys.stderr)
        return 143 if isinstance(exc, _Terminated) else 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    return 1 if report["failed"] else 0


class _Terminated(Exception):
    """SIGTERM arrived: unwind like Ctrl-C (the workers are stopped, the finished takes kept)."""


def _stop_on_sigterm():
    """Turn SIGTERM into _Terminated in the main thread (it printed a traceback at the signal); the old handler."""
    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum, frame):
        raise _Terminated()

    return signal.signal(signal.SIGTERM, handler)


COMMAND = Command(add_parser, run)
