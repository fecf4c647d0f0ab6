"""`facegraph preview GRAPH`: run a graph with a live browser preview added (sink.preview).

The command comes from this plugin's `facegraph_cli_commands` hook (engine/cli/commands.py).
"""

from __future__ import annotations

import argparse
import sys

from facegraph.engine.cli.commands import Command
from facegraph.engine.errors import FacegraphError, GraphError
from facegraph.engine.graph import build_graph
from facegraph.engine.spec import apply_overrides, load_spec


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the `preview` subcommand on the main parser's subparsers."""
    parser = sub.add_parser("preview", help="run a graph with a live web page of it (frame, weights, 3D rig)")
    parser.add_argument("graph", help="graph YAML file")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="NODE.KEY=VALUE",
                        help="override a node's config value (repeatable)")
    parser.add_argument("--mode", choices=("live", "offline"), help="override the graph's mode")
    parser.add_argument("--port", type=int, default=0, help="the page's TCP port (default: a free one)")
    parser.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1)")
    parser.add_argument("--remote", action="store_true",
                        help="allow a --host other than loopback (anyone reaching it sees the camera)")
    parser.add_argument("--rig", help="rig.yaml shown in 3D (default: the one next to the mapper's file)")
    parser.add_argument("--mapper", dest="mappers", action="append", default=[], metavar="FILE",
                        help="a mapper file the page offers (repeatable)")
    parser.add_argument("--calibration", default="", metavar="NAME",
                        help="your calibration name: the regressor's neutral, the page's calibration routine, and "
                             "the mapper calibrated to you when saved (facegraph calibrate)")
    parser.add_argument("--hold", action="store_true",
                        help="when the graph ends (a clip, an image), keep the page up with the last frame until Ctrl-C")
    parser.add_argument("--stats", action="store_true", help="print a stats table at exit (stderr)")


def run(args: argparse.Namespace) -> int:
    """Validate the graph, add the preview node, run until the graph ends or Ctrl-C."""
    from facegraph.engine.runtime import EXIT_OK, EXIT_SIGINT, RunResult

    from facegraph.plugins.preview.guard import is_loopback
    from facegraph.plugins.preview.insert import PREVIEW_ID, PreviewOptions, insert_preview

    if not is_loopback(args.host) and not args.remote:
        raise FacegraphError(f"--host {args.host}: not a loopback address; add --remote to serve other machines "
                             "(whoever reaches it sees the camera)")
    if not 0 <= args.port <= 65535:
        raise FacegraphError(f"--port {args.port}: expected 0-65535 (0 = a free port)")

    spec = load_spec(args.graph)
    apply_overrides(spec, args.overrides)
    if args.mode is not None:
        spec.mode = args.mode
    graph = build_graph(spec)   # the user's graph alone first: its own mistakes are named as usual
    from facegraph.plugins.calibration.store import check_name

    if args.calibration and check_name(args.calibration):
        raise FacegraphError(f"--calibration: {check_name(args.calibration)}")
    options = PreviewOptions(args.host, args.port, args.remote, args.rig, args.mappers, args.calibration, args.hold)
    try:
        insert_preview(spec, graph, options)
    except ValueError as exc:
        raise GraphError(f"preview: {exc}", file=spec.file) from None
    graph = build_graph(spec)
    result = graph.run(handle_signals=True, progress=False)
    if args.hold and result.exit_code == EXIT_SIGINT and getattr(graph.nodes[PREVIEW_ID], "held", False):
        # Ctrl-C only ended the hold of a graph that had finished: the run itself went well
        result = RunResult(EXIT_OK, result.stats, None)
    if args.stats:
        print(result.stats.table(), file=sys.stderr)
    if result.message:
        print(f"facegraph: {result.message}", file=sys.stderr)
    return result.exit_code


COMMAND = Command(add_parser, run)
