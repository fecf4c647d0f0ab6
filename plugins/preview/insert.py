"""`facegraph preview GRAPH`: add a sink.preview node to a graph, wired to what the graph has.

The frame comes from the first source that makes one, landmarks and expression from the last
node making each, the weights from the last Weights output that feeds a sink (else the last
one). A mapper.mlp/linear node gets a control port (a free one, if it had none) and the page a
menu of its file, the mapper files of sibling rig folders and any `--mapper` given; a
filter.calibrate, or a regressor.geometry/appearance with a `calibration` name (or `--calibration
NAME`), gets a trigger port for the neutral button; with that name and a mapper.mlp the page also
runs the calibration routine (mappers/routine.py), and a saved calibration of that mapper is loaded. The rig is `--rig`, else the rig.yaml next to the mapper's file; each mapper
in the menu with a rig.yaml beside it shows that rig when it is loaded.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

from facegraph.engine.graph import Graph
from facegraph.engine.node import Source, is_sink
from facegraph.engine.spec import GraphSpec, InputSpec, NodeSpec
from facegraph.plugins.net.udp_peer import free_udp_port

log = logging.getLogger("facegraph")

PREVIEW_ID = "preview"
MAPPER_TYPES = {"mapper.mlp": "model", "mapper.linear": "path"}
# The ARKit-named sample rig: the face the page shows for weights without a rig of their own (most
# shipped graphs send ARKit names through mapper.rename); in a checkout, beside the graphs.
ARKIT_SAMPLE_RIG = Path(__file__).resolve().parents[2] / "graphs" / "rigs" / "facs50" / "arkit52.yaml"
TRIGGERS = {"filter.calibrate": "/facegraph/calibrate", "regressor.geometry": "/facegraph/neutral",
            "regressor.appearance": "/facegraph/neutral"}
NEUTRAL_TYPES = ("regressor.geometry", "regressor.appearance")   # a capture trigger the routine's neutral uses
PORT_TYPES = {"frame": "Frame", "landmarks": "Landmarks", "expression": "Expression", "weights": "Weights"}


@dataclass
class PreviewOptions:
    host: str = "127.0.0.1"
    port: int = 0
    remote: bool = False
    rig: str | None = None
    mappers: list[str] = field(default_factory=list)
    calibration: str = ""    # --calibration NAME: the regressor's neutral and the page's routine use this name
    hold: bool = False       # --hold: keep the page up after a finite graph ends


def _outputs(graph: Graph, type_name: str) -> list[tuple[str, str]]:
    """(node, port) of every output of that type, in the graph's topological order."""
    found = []
    for node_id in graph.order:
        for port in type(graph.nodes[node_id]).outputs:
            if graph.port_types.get((node_id, port)) is not None and graph.port_types[(node_id, port)].name == type_name:
                found.append((node_id, port))
    return found


def _wires(graph: Graph) -> dict[str, tuple[str, str]]:
    wires = {}
    frames = [o for o in _outputs(graph, "Frame") if isinstance(graph.nodes[o[0]], Source)]
    if frames:
        wires["frame"] = frames[0]
    for port in ("landmarks", "expression"):
        found = _outputs(graph, PORT_TYPES[port])
        if found:
            wires[port] = found[-1]
    weights = _outputs(graph, "Weights")
    fed = {(w.node, w.output) for n in graph.spec.nodes if is_sink(graph.nodes[n.id]) for w in n.inputs.values()}
    feeding = [o for o in weights if o in fed]
    if feeding or weights:
        wires["weights"] = (feeding or weights)[-1]
    return wires


def _sibling_mappers(path: Path) -> list[str]:
    """The same-named mapper files of the rig folders next to this one (graphs/rigs/*/mapper.onnx)."""
    return sorted(str(p) for p in path.parent.parent.glob(f"*/{path.name}") if p != path)


def _fits(name: str, model: str, folder: str) -> bool:
    """Whether performer `name` has a saved calibration of this mapper file (said in the log either way)."""
    from facegraph.plugins.calibration.store import CalibrationFileError, calibrations_dir
    from facegraph.plugins.mappers import calibration
    from facegraph.plugins.mappers.mapper_files import MapperFileError

    try:
        proto, digest = calibration.read_model(model)
        calibration.load(calibrations_dir(folder), name, calibration.identity(proto, digest), model)
    except (CalibrationFileError, MapperFileError) as exc:
        log.info("preview: mapping uncalibrated (%s)", exc)
        return False
    log.info("preview: mapping with calibration '%s'", name)
    return True


def insert_preview(spec: GraphSpec, graph: Graph, options: PreviewOptions) -> NodeSpec:
    """Add the preview node (and control ports) to `spec`, built from the validated `graph`."""
    if spec.node(PREVIEW_ID) is not None:
        raise ValueError(f"the graph already has a node '{PREVIEW_ID}'")
    config: dict = {"host": options.host, "port": options.port, "remote": options.remote, "hold": options.hold}
    mappers = list(options.mappers)
    rig = options.rig
    for node in spec.nodes:
        key = MAPPER_TYPES.get(node.type)
        if key is None or "mapper_port" in config:
            continue
        current = Path(str(node.config.get(key, "")))
        if not node.config.get("control_port"):
            node.config["control_port"] = free_udp_port()
        config.update(mapper_node=node.id, mapper_port=node.config["control_port"],
                      mapper_host=node.config.get("control_host", "127.0.0.1"))
        mappers = [str(current), *[m for m in _sibling_mappers(current) if m not in mappers], *mappers]
        if rig is None and (current.parent / "rig.yaml").is_file():
            rig = str(current.parent / "rig.yaml")
    if "mapper_port" in config:
        config["mappers"] = list(dict.fromkeys(mappers))
        node = spec.node(config["mapper_node"])   # the menu's files are the ones its control port may load
        node.config["control_allow"] = list(dict.fromkeys([*node.config.get("control_allow", []),
                                                           *(str(Path(m).parent) for m in config["mappers"])]))
        # each mapper's own rig, where its folder has one (graphs/rigs/NAME/{mapper.onnx, rig.yaml}):
        # loading it from the page then shows that rig in 3D
        beside = [Path(m).parent / "rig.yaml" for m in config["mappers"]]
        if any(p.is_file() for p in beside):
            config["mapper_rigs"] = [str(p) if p.is_file() else "" for p in beside]
    mapper = next((n for n in spec.nodes if n.type == "mapper.mlp"), None)
    regressor = spec.node(mapper.inputs["expression"].node) if mapper and "expression" in mapper.inputs else None
    if options.calibration and regressor is not None and regressor.type in NEUTRAL_TYPES:
        regressor.config["calibration"] = options.calibration
    for node in spec.nodes:
        address = TRIGGERS.get(node.type)
        if address is None:
            continue
        if node.type in NEUTRAL_TYPES and not node.config.get("calibration"):
            log.info("preview: --calibration NAME (or --set %s.calibration=NAME) for a capture-neutral button "
                     "and the calibration routine", node.id)
            continue
        if node.config.get("osc_port") is None:
            node.config["osc_port"] = free_udp_port()
        config.update(neutral_port=node.config["osc_port"], neutral_host=node.config.get("osc_host", "127.0.0.1"),
                      neutral_address=node.config.get("osc_address", address),
                      calibration_neutral=node is regressor)
        break
    name = options.calibration or (regressor.config.get("calibration", "") if regressor is not None else "")
    if mapper is not None and name:
        config.update(calibration_name=name, calibration_model=str(mapper.config.get("model", "")),
                      calibration_dir=str(regressor.config.get("dir", "")) if regressor is not None else "")
        mapper.config.setdefault("dir", config["calibration_dir"])   # where the routine saves, it loads from
        if not mapper.config.get("calibration") and _fits(name, config["calibration_model"], mapper.config["dir"]):
            mapper.config["calibration"] = name
    wires = _wires(graph)
    if not wires:
        raise ValueError("nothing to preview: no node makes a Frame, Landmarks, Expression or Weights")
    if rig is None and "weights" in wires and ARKIT_SAMPLE_RIG.is_file():
        rig = str(ARKIT_SAMPLE_RIG)
        log.info("preview: no rig for the weights; the 3D view shows the ARKit sample rig (%s; its shapes move "
                 "for ARKit names); another with --rig RIG.yaml", ARKIT_SAMPLE_RIG.name)
    if rig:
        config["rig"] = rig
    preview = NodeSpec(PREVIEW_ID, "sink.preview", config,
                       {port: InputSpec(port, node, out) for port, (node, out) in wires.items()})
    spec.nodes.append(preview)
    return preview
