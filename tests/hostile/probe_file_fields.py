"""Run by test_file_fields.py in a child process (a blocking open in C cannot be interrupted): every
node type's `file="read"` config field, pointed at a FIFO, /dev/zero and a folder, validated and
opened as the runtime would. One JSON line per probe: how it ended."""

from __future__ import annotations

import json
import os
import sys
import traceback
from pathlib import Path

from facegraph.engine.errors import FacegraphError
from facegraph.engine.registry import load_registry
from facegraph.engine.testing import open_node

OTHER_REQUIRED = {"sink.calibration": {"name": "me"}}   # required fields that are not files


def probes(folder: Path):
    fifo = folder / "fifo"
    if not fifo.exists():
        os.mkfifo(fifo)
    kinds = {"fifo": str(fifo), "folder": str(folder)}
    if os.path.exists("/dev/zero"):
        kinds["dev_zero"] = "/dev/zero"
    registry = load_registry()
    for type_name, cls in sorted(registry.types.items()):
        fields = cls.config_schema.fields
        reads = [name for name, f in fields.items() if f.file == "read"]
        for field in reads:
            for kind, path in kinds.items():
                config = dict(OTHER_REQUIRED.get(type_name, {}))
                for other in reads:   # the node's other required files: a path that does not exist
                    if other != field and fields[other].required:
                        config[other] = str(folder / "missing")
                config[field] = path
                yield type_name, cls, field, kind, config


def main() -> int:
    folder = Path(sys.argv[1])
    for type_name, cls, field, kind, config in probes(folder):
        print(json.dumps({"type": type_name, "field": field, "kind": kind, "outcome": "started"}), flush=True)
        try:
            cls.check_config(cls.config_schema.validate(config))
            node, _ = open_node(cls, config)
            node.close()
            outcome, message = "opened", ""
        except (FacegraphError, ValueError) as exc:   # ConfigError, NodeError, GraphError: the one-line kind
            outcome, message = "refused", str(exc)
        except Exception as exc:   # anything else is a traceback for the user
            outcome, message = "traceback", "".join(traceback.format_exception_only(type(exc), exc)).strip()
        print(json.dumps({"type": type_name, "field": field, "kind": kind, "outcome": outcome,
                          "message": message[:300]}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
