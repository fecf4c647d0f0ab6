"""`facegraph calibrate GRAPH --name NAME`: the calibration routine on a graph's mapper, from the terminal.

The graph runs as it is (a camera, or `--set` a video file), with a sink.calibration node added on
the Expression its mapper.mlp reads; the regressor feeding it (regressor.geometry/appearance)
gets `calibration: NAME` and a capture trigger, so the routine's neutral is also its neutral.
Afterwards `--set REGRESSOR.calibration=NAME --set MAPPER.calibration=NAME` (or the same keys in
the graph file) runs the graph calibrated; the command prints that line.
"""

from __future__ import annotations

import argparse
import sys

from facegraph.engine.cli.commands import Command
from facegraph.engine.errors import FacegraphError, GraphError

NODE_ID = "calibration"
NEUTRAL_TYPES = ("regressor.geometry", "regressor.appearance")


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("calibrate", help="calibrate a graph's mapper to your face: a neutral and prompted poses")
    parser.add_argument("graph", help="graph YAML file with a mapper.mlp node (e.g. graphs/webcam_rig_vmc.yaml)")
    parser.add_argument("--name", required=True, help="calibration name to save under (letters, digits, -_.)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="NODE.KEY=VALUE",
                        help="override a node's config value (repeatable), e.g. cam.path=me.mp4")
    parser.add_argument("--node", help="the mapper.mlp node to calibrate (default: the graph's first)")
    parser.add_argument("--poses", nargs="+", default=[], metavar="POSE", help="only these poses (by name)")
    parser.add_argument("--countdown", type=float, default=2.0, help="seconds to get ready for each pose (2)")
    parser.add_argument("--hold", type=float, default=2.0, help="seconds to hold each pose (2)")
    parser.add_argument("--dir", default="", help="calibrations folder (default: the user's data dir)")


def insert_routine(spec, args) -> tuple[str, str | None]:
    """Add the sink.calibration node to `spec`; (mapper node id, regressor node id or None)."""
    from facegraph.plugins.net.udp_peer import free_udp_port
    from facegraph.engine.spec import InputSpec, NodeSpec

    mappers = [n for n in spec.nodes if n.type == "mapper.mlp" and (args.node is None or n.id == args.node)]
    if not mappers:
        where = f"no mapper.mlp node '{args.node}'" if args.node else "no mapper.mlp node"
        raise GraphError(f"calibrate: the graph has {where} to calibrate", file=spec.file)
    mapper = mappers[0]
    wire = mapper.inputs.get("expression")
    if wire is None:
        raise GraphError(f"calibrate: node '{mapper.id}' has no expression input", file=spec.file)
    if spec.node(NODE_ID) is not None:
        raise GraphError(f"calibrate: the graph already has a node '{NODE_ID}'", file=spec.file)
    config = {"name": args.name, "model": mapper.config.get("model", ""), "dir": args.dir,
              "countdown": args.countdown, "hold": args.hold, "poses": list(args.poses)}
    regressor = spec.node(wire.node)
    neutral = None
    if regressor is not None and regressor.type in NEUTRAL_TYPES:
        regressor.config["calibration"] = args.name
        regressor.config["capture"] = False
        if args.dir:
            regressor.config["dir"] = args.dir
        if regressor.config.get("osc_port") is None:
            regressor.config["osc_port"] = free_udp_port()
        config.update(neutral_port=regressor.config["osc_port"],
                      neutral_host=regressor.config.get("osc_host", "127.0.0.1"),
                      neutral_address=regressor.config.get("osc_address", "/facegraph/neutral"))
        neutral = regressor.id
    spec.nodes.append(NodeSpec(NODE_ID, "sink.calibration", config,
                               {"expression": InputSpec("expression", wire.node, wire.output)}))
    return mapper.id, neutral


def run(args: argparse.Namespace) -> int:
    from facegraph.engine.graph import build_graph
    from facegraph.engine.spec import apply_overrides, load_spec

    spec = load_spec(args.graph)
    apply_overrides(spec, args.overrides)
    build_graph(spec)   # the user's graph alone first: its own mistakes are named as usual
    mapper, regressor = insert_routine(spec, args)
    if regressor is None:
        print(f"facegraph: the mapper's regressor keeps no neutral: the routine's neutral calibrates the "
              f"mapper only", file=sys.stderr)
    graph = build_graph(spec)
    result = graph.run(handle_signals=True, progress=False)
    if result.message:
        print(f"facegraph: {result.message}", file=sys.stderr)
    outcome = getattr(graph.nodes[NODE_ID], "outcome", None)
    if outcome is None or outcome[0] != "saved":
        if result.exit_code:
            return result.exit_code
        raise FacegraphError(f"calibrate: {outcome[1] if outcome else 'the routine did not run'}")
    keys = " ".join(f"--set {node}.calibration={args.name}" + (f" --set {node}.dir={args.dir}" if args.dir else "")
                    for node in (regressor, mapper) if node)
    print(f"use it: facegraph run {args.graph} {keys}")
    return 0


COMMAND = Command(add_parser, run)
