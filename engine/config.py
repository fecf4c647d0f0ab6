"""Config schemas: typed fields with defaults and one-line docs; unknown keys are errors."""

from __future__ import annotations

import copy
import math
import reprlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

from facegraph.engine.errors import ConfigError, did_you_mean

REQUIRED = object()

_TYPE_NAMES = {bool: "bool", int: "int", float: "float", str: "str", list: "list", dict: "map"}


def short_repr(value: Any, width: int = 40) -> str:
    """A repr of at most `width` characters whose cost is bounded too: a YAML alias bomb (a billion
    laughs) is small in memory but its full repr() is not, so depth and lengths are capped first."""
    text = _BOUNDED.repr(value)
    return text if len(text) <= width else text[:width - 3] + "..."


def _bounded_repr() -> reprlib.Repr:
    bounded = reprlib.Repr()   # attributes, not keywords: Python 3.11's Repr takes none
    bounded.maxlevel, bounded.maxstring, bounded.maxother, bounded.maxlong = 3, 60, 60, 60
    bounded.maxlist = bounded.maxtuple = bounded.maxdict = bounded.maxset = 8
    return bounded


_BOUNDED = _bounded_repr()


def _describe(value: Any) -> str:
    kind = _TYPE_NAMES.get(type(value), type(value).__name__)
    return f"{kind} {short_repr(value)}"


@dataclass(frozen=True)
class Field:
    """One config key: `kind` is bool/int/float/str/list/dict, or a tuple of them (e.g. (int, str)).

    `items` types list elements; `choices`, `min`, `max` bound values;
    `check` is an extra validator returning an error message or None. `file` is "read" or
    "write" for a field that names a file the node reads or writes: `facegraph batch` points a
    source's read field at each input and the write fields at per-input outputs, and ships the
    other read files to Ray workers (engine/batch/plan.py). `store_model` names the model-store
    entry an empty value of a model field stands for; `facegraph batch` ships it to Ray workers.
    """

    kind: type | tuple[type, ...]
    default: Any = REQUIRED
    doc: str = ""
    min: float | None = None
    max: float | None = None
    choices: Sequence[Any] | None = None
    items: type | tuple[type, ...] | None = None
    check: Callable[[Any], str | None] | None = None
    file: str | None = None
    store_model: str = ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def type_label(self) -> str:
        kinds = self.kind if isinstance(self.kind, tuple) else (self.kind,)
        label = " or ".join(_TYPE_NAMES.get(k, k.__name__) for k in kinds)
        if self.items is not None:
            items = self.items if isinstance(self.items, tuple) else (self.items,)
            label += " of " + "/".join(_TYPE_NAMES.get(k, k.__name__) for k in items)
        return label

    def coerce(self, name: str, value: Any) -> Any:
        """Return the value converted to this field's type, or raise ConfigError."""
        kinds = self.kind if isinstance(self.kind, tuple) else (self.kind,)
        value = _coerce_kind(name, value, kinds, self.type_label())
        if self.items is not None and isinstance(value, list):
            items = self.items if isinstance(self.items, tuple) else (self.items,)
            value = [_coerce_kind(f"{name}[{i}]", v, items, self.type_label()) for i, v in enumerate(value)]
        if self.choices is not None and value not in self.choices:
            options = ", ".join(str(c) for c in self.choices)
            raise ConfigError(name, f"expected one of {options}, found {value!r}"
                              + did_you_mean(str(value), [str(c) for c in self.choices]))
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if self.min is not None and value < self.min:
                raise ConfigError(name, f"expected a value >= {self.min}, found {value}")
            if self.max is not None and value > self.max:
                raise ConfigError(name, f"expected a value <= {self.max}, found {value}")
        if self.check is not None:
            problem = self.check(value)
            if problem:
                raise ConfigError(name, problem)
        return value


def _coerce_kind(name: str, value: Any, kinds: tuple[type, ...], label: str) -> Any:
    for kind in kinds:
        if kind is bool and isinstance(value, bool):
            return value
        if kind is int and isinstance(value, int) and not isinstance(value, bool):
            return value
        if kind is float and isinstance(value, (int, float)) and not isinstance(value, bool):
            if not math.isfinite(value):
                raise ConfigError(name, f"expected a finite number, found {value}")
            return float(value)
        if kind is str and isinstance(value, str):
            return value
        if kind is list and isinstance(value, (list, tuple)):
            return list(value)
        if kind is dict and isinstance(value, Mapping):
            return dict(value)
    raise ConfigError(name, f"expected {label}, found {_describe(value)}")


class Schema:
    """An ordered set of Fields; `validate` returns a namespace of checked values."""

    def __init__(self, **fields: Field):
        self.fields: dict[str, Field] = fields

    def __or__(self, other: "Schema") -> "Schema":
        """The fields of both, in order; a field of `other` replaces a same-named one where it stood."""
        return Schema(**{**self.fields, **other.fields})

    def validate(self, raw: Mapping[str, Any] | None) -> SimpleNamespace:
        """Check `raw` against the schema: unknown keys, missing keys, types, ranges."""
        raw = dict(raw or {})
        for key in raw:
            if key not in self.fields:
                known = ", ".join(self.fields) or "none"
                raise ConfigError(key, f"unknown key{did_you_mean(key, self.fields)} (known: {known})")
        values = {}
        for name, spec in self.fields.items():
            if name in raw:
                values[name] = spec.coerce(name, raw[name])
            elif spec.required:
                raise ConfigError(name, f"missing; expected {spec.type_label()}")
            else:
                values[name] = copy.deepcopy(spec.default)
        return SimpleNamespace(**values)
