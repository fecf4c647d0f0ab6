"""One input of a batch, run in whichever process the engine picked: the graph, then its report row.

    row = run_job(plan_text, graph_file, overrides, source_node)   # {"frames", "seconds", "status", "error"}

The graph is built from its text (the file name only labels errors), so a Ray worker on
another machine needs no copy of it. A failure of this input, the user's or a node's, is its
row's `error`; nothing raised here stops the other inputs.
"""

from __future__ import annotations

import logging
import time

from facegraph.engine.errors import FacegraphError
from facegraph.engine.graph import build_graph
from facegraph.engine.spec import apply_overrides, parse_spec

log = logging.getLogger("facegraph")


def run_job(graph_text: str, graph_file: str, overrides: list[str], source_node: str) -> dict:
    """Run the graph once, offline; the row has frames (packets the source emitted), seconds, status, error."""
    started = time.monotonic()
    row = {"status": "failed", "frames": 0, "seconds": 0.0, "error": None}
    try:
        spec = parse_spec(graph_text, graph_file)
        apply_overrides(spec, overrides)
        spec.mode = "offline"   # every frame of every take, nothing dropped
        result = build_graph(spec).run()
        row["frames"] = result.stats.nodes[source_node].packets_out
        if result.exit_code == 0:
            row["status"] = "done"
        else:
            row["error"] = result.message or f"the graph stopped with exit status {result.exit_code}"
    except FacegraphError as exc:   # a node could not open: not a video, a missing model, ...
        row["error"] = str(exc).splitlines()[0]
    except Exception as exc:  # a bug in a node must not take the other inputs down; it is this row's error
        log.debug("batch input failed", exc_info=True)
        row["error"] = f"{type(exc).__name__}: {exc}"
    row["seconds"] = round(time.monotonic() - started, 3)
    return row
