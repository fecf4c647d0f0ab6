"""YAML as graph and rig files need it: safe, strict about duplicate keys, no YAML 1.1 surprises.

    data = load_yaml(text)            # YAMLError (with a position) for a duplicate key
    value = scalar("12:30")           # '12:30', not 750 (YAML 1.1 reads it in base 60)

PyYAML implements YAML 1.1: `12:30` is the integer 750 and a repeated key silently keeps the
last value. Both are user mistakes a graph must report, so the loader is a SafeLoader whose
integer and float resolvers are YAML 1.2's and whose mappings refuse a key seen twice. The C
loader is used when libyaml is installed (the pure-Python one was most of a large graph's
validation time).
"""

from __future__ import annotations

import re
from typing import Any

import yaml

_Base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_INT = re.compile(r"^(?:[-+]?(?:0|[1-9][0-9_]*)|0x[0-9a-fA-F_]+|0o[0-7_]+)$")
_FLOAT = re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9][0-9_]*(?:\.[0-9_]*)?)(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)"
                    r"|\.(?:nan|NaN|NAN))$")


class StrictLoader(_Base):
    """SafeLoader with YAML 1.2 numbers and no duplicate keys."""


StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers
            if tag not in ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")]
    for first, resolvers in _Base.yaml_implicit_resolvers.items()}
StrictLoader.add_implicit_resolver("tag:yaml.org,2002:int", _INT, list("-+0123456789"))
StrictLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))


def _mapping(loader: StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            duplicate = key in seen
        except TypeError:   # an unhashable key: the base constructor words that error
            break
        if duplicate:
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)


def load_yaml(text: str) -> Any:
    """Parse `text`; yaml.YAMLError for a syntax error or a duplicate key, ValueError for a number
    Python refuses (a 5,000-digit integer)."""
    return yaml.load(text, Loader=StrictLoader)  # noqa: S506 - StrictLoader is a SafeLoader


def scalar(text: str) -> Any:
    """A `--set` value: YAML 1.2 scalar or flow collection; a bare `-` stays the string '-' (stdout)."""
    if not text.strip():
        return ""
    if text.strip() == "-":
        return "-"
    try:
        value = load_yaml(text)
    except (yaml.YAMLError, ValueError):
        return text  # not valid YAML: take it as a plain string
    if "#" in text and str(value).count("#") < text.count("#"):
        # YAML read ` #...` as a comment (`src.path=take #2.mp4` would open `take`): a value is never
        # cut short, so it is taken as typed
        return text
    return value
