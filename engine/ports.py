"""Port types: the contract of what flows on an edge, checked before a graph runs."""

from __future__ import annotations

from dataclasses import dataclass, field, replace


@dataclass(frozen=True)
class PortType:
    """A named packet type. `ANY` accepts and feeds every type.

    `SameAs(port)` on an output means "the type that arrives on input `port`",
    resolved during validation (pass-through nodes such as util.delay).
    """

    name: str
    doc: str = field(default="", compare=False)
    detail: str = ""
    # default depth of an offline (block) queue carrying this type; None = the runtime's
    block_capacity: int | None = field(default=None, compare=False)

    def of(self, detail: str) -> "PortType":
        """A refined type, e.g. Expression.of("mediapipe.blendshapes52"): the coefficient set.

        A refined input accepts only the same refinement (or an unrefined output);
        an unrefined input accepts every refinement.
        """
        return replace(self, detail=detail)

    def accepts(self, other: "PortType") -> bool:
        """True when a packet of type `other` may enter a port of this type."""
        if self.name == "Any" or other.name == "Any":
            return True
        if self.name != other.name:
            return False
        return not self.detail or not other.detail or self.detail == other.detail

    def __str__(self) -> str:
        return f"{self.name}[{self.detail}]" if self.detail else self.name


@dataclass(frozen=True)
class SameAs:
    """Output type placeholder: the resolved type of input `port`."""

    port: str

    def __str__(self) -> str:
        return f"same as input '{self.port}'"


@dataclass(frozen=True)
class OneOf(PortType):
    """An input type accepting any of `options` (e.g. Weights or Expression); use `one_of(...)`.

    Meant for inputs: a pass-through node pairs it with `Output(SameAs(port))`, so what
    flows downstream keeps the exact upstream type.
    """

    options: tuple[PortType, ...] = ()

    def accepts(self, other: PortType) -> bool:
        if other.name == "Any":
            return True
        return any(option.accepts(other) for option in self.options)


def one_of(*options: PortType) -> OneOf:
    """An input type that accepts each of `options`, shown as 'Weights|Expression'."""
    return OneOf("|".join(str(o) for o in options), "one of: " + ", ".join(o.name for o in options),
                 options=tuple(options))


ANY = PortType("Any", "any value")
# Offline frame queues stay short: 256 queued 640x480 frames would hold 236 MB per edge,
# and a decoder is never so far ahead that a deep frame queue would help throughput.
FRAME = PortType("Frame", "HxWx3 uint8 image in BGR order (OpenCV's), or HxW / HxWx4", block_capacity=16)

_REGISTRY: dict[str, PortType] = {}


def register_port_type(port_type: PortType) -> PortType:
    """Make a port type known by name (used by config such as source.zmq's `type`)."""
    existing = _REGISTRY.get(port_type.name)
    if existing is not None and existing is not port_type:
        raise ValueError(f"port type '{port_type.name}' is already registered differently")
    _REGISTRY[port_type.name] = port_type
    return port_type


def port_type_named(name: str) -> PortType | None:
    """The registered port type called `name`, or None."""
    return _REGISTRY.get(name)


def port_type_names() -> list[str]:
    """Names of every registered port type."""
    return sorted(_REGISTRY)


for _t in (ANY, FRAME):
    register_port_type(_t)
