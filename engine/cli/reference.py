"""The node reference page (docs/nodes-reference.md), generated from the registry.

    .venv/bin/python -m facegraph.engine.cli.reference > docs/nodes-reference.md

Every registered node type with its one-line doc, plugin, ports and config fields, as
`facegraph describe` shows them; tests/test_docs.py fails when the committed page differs
from what the registry says, or when a node type, port or field has no doc.
"""

from __future__ import annotations

import json

from facegraph.engine.registry import Registry, load_registry


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def node_section(registry: Registry, type_name: str) -> list[str]:
    """The Markdown lines of one node type."""
    cls = registry.types[type_name]
    lines = [f"## `{type_name}`", "", _cell(cls.description()), "", f"Plugin: `{registry.origin[type_name]}`.", ""]
    for title, ports in (("Inputs", cls.inputs), ("Outputs", cls.outputs)):
        if not ports:
            continue
        lines += [f"| {title.lower()} | type | |", "|---|---|---|"]
        for name, port in ports.items():
            flags = " (side input)" if getattr(port, "side", False) else (
                " (optional)" if getattr(port, "optional", False) else "")
            kind = str(port.type).replace("|", " or ")   # a bare | would end the table cell
            lines.append(f"| `{name}` | `{kind}` | {_cell(port.doc)}{flags} |")
        lines.append("")
    if cls.config_schema.fields:
        lines += ["| config | type | default | |", "|---|---|---|---|"]
        for name, field in cls.config_schema.fields.items():
            default = "required" if field.required else f"`{json.dumps(field.default)}`"
            lines.append(f"| `{name}` | {field.type_label()} | {default} | {_cell(field.doc)} |")
        lines.append("")
    return lines


def node_reference(registry: Registry | None = None) -> str:
    """The whole page: every node type of the built-in plugins, sorted by type name."""
    registry = registry or load_registry(entry_points=False)
    lines = ["# Node reference", "",
             "Generated from the registry by `python -m facegraph.engine.cli.reference`; "
             "`facegraph describe TYPE` shows the same for any installed type, plugins' included.", ""]
    for type_name in sorted(registry.types):
        lines += node_section(registry, type_name)
    return "\n".join(lines).rstrip() + "\n"


if __name__ == "__main__":
    print(node_reference(), end="")
