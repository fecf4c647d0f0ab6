"""facegraph live: a Blender add-on that sets a character's shape keys from facegraph's OSC stream.

Install: `facegraph blender addon --out DIR` writes this file as DIR/facegraph_live.py; in Blender,
Edit > Preferences > Add-ons > Install from Disk. The panel (3D View > Sidebar > facegraph) sets the
host and port to listen on (127.0.0.1:39539 by default, VMC's port), the layout facegraph sends
(`vmc`: /VMC/Ext/Blend/Val name value ... /VMC/Ext/Blend/Apply, sink.osc protocol vmc; or `arkit`:
PREFIX/NAME value, sink.osc protocol arkit), the object and a name map (JSON {"eyeBlinkLeft":
"Blink_L"}). Start listens; a timer (60 a second) applies the newest frame.

Standard library only (Blender's Python has no pyzmq or python-osc): a small OSC reader,
bounded (datagrams of at most 64 KB, bundles nested at most 4 deep, strings of at most 256
bytes); anything malformed is skipped and counted. bpy is imported only inside Blender's
callbacks, so the receive-and-apply part (Receiver, apply) is plain Python.
"""

# no `from __future__ import annotations`: Blender evaluates the PropertyGroup annotations below
import json
import math
import socket
import struct

bl_info = {
    "name": "facegraph live",
    "author": "facegraph",
    "version": (0, 1, 0),
    "blender": (4, 2, 0),
    "location": "3D View > Sidebar > facegraph",
    "description": "Shape keys driven live by facegraph's OSC stream (VMC or ARKit layout)",
    "category": "Animation",
}

MAX_DATAGRAM = 65536
MAX_DEPTH = 4
MAX_STRING = 256
VMC_VAL, VMC_APPLY = "/VMC/Ext/Blend/Val", "/VMC/Ext/Blend/Apply"


class OscError(ValueError):
    """A datagram that is not well-formed OSC."""


def _string(data: bytes, at: int) -> tuple[str, int]:
    end = data.find(b"\0", at, at + MAX_STRING)
    if end < 0:
        raise OscError("unterminated or overlong string")
    text = data[at:end].decode("utf-8", "strict")
    return text, at + ((end - at) // 4 + 1) * 4


def _message(data: bytes) -> tuple[str, list]:
    address, at = _string(data, 0)
    if not address.startswith("/"):
        raise OscError("address does not start with /")
    if at >= len(data):
        return address, []
    tags, at = _string(data, at)
    if not tags.startswith(","):
        raise OscError("no type tags")
    args = []
    for tag in tags[1:]:
        if tag in "fi":
            if at + 4 > len(data):
                raise OscError("argument past the end")
            args.append(struct.unpack(">f" if tag == "f" else ">i", data[at:at + 4])[0])
            at += 4
        elif tag == "s":
            text, at = _string(data, at)
            args.append(text)
        elif tag in "TF":
            args.append(tag == "T")
        else:
            raise OscError(f"unsupported type tag {tag!r}")
    return address, args


def parse(data: bytes, depth: int = 0) -> list[tuple[str, list]]:
    """The (address, arguments) of a datagram: one message, or a bundle's elements in order."""
    if depth > MAX_DEPTH:
        raise OscError("bundles nested too deep")
    if not data.startswith(b"#bundle\0"):
        return [_message(data)]
    out, at = [], 16   # "#bundle\0" + 8-byte time tag
    while at < len(data):
        if at + 4 > len(data):
            raise OscError("bundle element size past the end")
        size = struct.unpack(">i", data[at:at + 4])[0]
        if size <= 0 or at + 4 + size > len(data) or size % 4:
            raise OscError("bad bundle element size")
        out += parse(data[at + 4:at + 4 + size], depth + 1)
        at += 4 + size
    return out


class Receiver:
    """A UDP socket facegraph sends to; `poll()` drains it and returns the newest complete frame {name: value}."""

    def __init__(self, host: str = "127.0.0.1", port: int = 39539, layout: str = "vmc", prefix: str = "/face"):
        if layout not in ("vmc", "arkit"):
            raise ValueError(f"layout: expected vmc or arkit, found {layout!r}")
        self.layout, self.prefix = layout, prefix.rstrip("/") + "/"
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.pending: dict[str, float] = {}
        self.frames = self.bad = 0

    def poll(self, most: int = 256) -> dict[str, float]:
        """Every datagram waiting (up to `most`); the values of the newest frame they complete ({} if none)."""
        newest: dict[str, float] = {}
        for _ in range(most):
            try:
                data = self.sock.recv(MAX_DATAGRAM)
            except OSError:   # BlockingIOError: nothing more waiting; any other error ends this poll too
                break
            try:
                messages = parse(data)
            except (OscError, UnicodeDecodeError, struct.error):
                self.bad += 1
                continue
            for address, args in messages:
                if self.layout == "vmc":
                    if address == VMC_VAL and len(args) == 2 and isinstance(args[0], str):
                        self.pending[args[0]] = float(args[1])
                    elif address == VMC_APPLY:
                        newest, self.pending = self.pending, {}
                        self.frames += 1
                elif address.startswith(self.prefix) and len(args) == 1 and isinstance(args[0], (int, float)):
                    newest[address[len(self.prefix):]] = float(args[0])
            if self.layout == "arkit" and newest:
                self.frames += 1
        return newest

    def close(self) -> None:
        self.sock.close()


def apply(obj, values: dict[str, float], names: dict[str, str] | None = None) -> int:
    """Set `obj`'s shape keys from {name: value} (`names` maps a weight name to a key name); how many were set.
    A value that is not finite is skipped; others are clamped to the key's slider range."""
    shape_keys = getattr(getattr(obj, "data", None), "shape_keys", None)
    if shape_keys is None:
        return 0
    blocks, names, count = shape_keys.key_blocks, names or {}, 0
    for name, value in values.items():
        block = blocks.get(names.get(name, name))
        if block is None or not math.isfinite(value):
            continue
        block.value = min(max(value, block.slider_min), block.slider_max)
        count += 1
    return count


# --- Blender: properties, the panel, start/stop and the timer ------------------------------------
_live: dict = {}


def step() -> float | None:
    """The timer: apply the newest frame to the panel's object; seconds until the next call (None: stop)."""
    import bpy

    receiver = _live.get("receiver")
    if receiver is None:
        return None
    values = receiver.poll()
    settings = bpy.context.scene.facegraph_live
    obj = bpy.data.objects.get(settings.object_name)
    if values and obj is not None:
        apply(obj, values, _live.get("names", {}))
    return 1.0 / 60.0


def start(settings) -> str:
    """Listen as the panel's settings say; '' or the reason it could not."""
    stop()
    try:
        names = json.loads(settings.name_map or "{}")
        if not isinstance(names, dict) or not all(isinstance(v, str) for v in names.values()):
            return "name map: expected a JSON object {\"weight\": \"shape key\"}"
        _live["receiver"] = Receiver(settings.host, settings.port, settings.layout, settings.prefix)
    except (OSError, ValueError) as exc:
        return f"cannot listen on {settings.host}:{settings.port}: {exc}"
    _live["names"] = names
    import bpy

    if not bpy.app.timers.is_registered(step):
        bpy.app.timers.register(step, first_interval=0.0, persistent=True)
    return ""


def stop() -> None:
    receiver = _live.pop("receiver", None)
    if receiver is not None:
        receiver.close()


def _classes():
    import bpy

    class Settings(bpy.types.PropertyGroup):
        host: bpy.props.StringProperty(name="Host", default="127.0.0.1")
        port: bpy.props.IntProperty(name="Port", default=39539, min=1, max=65535)
        layout: bpy.props.EnumProperty(name="Layout", items=[("vmc", "VMC", "sink.osc protocol vmc"),
                                                             ("arkit", "ARKit", "sink.osc protocol arkit")])
        prefix: bpy.props.StringProperty(name="Prefix", default="/face")
        object_name: bpy.props.StringProperty(name="Object", default="Face")
        name_map: bpy.props.StringProperty(name="Name map", default="{}")

    class Start(bpy.types.Operator):
        bl_idname, bl_label = "facegraph.live_start", "Start"

        def execute(self, context):
            problem = start(context.scene.facegraph_live)
            if problem:
                self.report({"ERROR"}, problem)
                return {"CANCELLED"}
            return {"FINISHED"}

    class Stop(bpy.types.Operator):
        bl_idname, bl_label = "facegraph.live_stop", "Stop"

        def execute(self, context):
            stop()
            return {"FINISHED"}

    class Panel(bpy.types.Panel):
        bl_idname, bl_label = "FACEGRAPH_PT_live", "facegraph live"
        bl_space_type, bl_region_type, bl_category = "VIEW_3D", "UI", "facegraph"

        def draw(self, context):
            settings = context.scene.facegraph_live
            for prop in ("host", "port", "layout", "prefix", "object_name", "name_map"):
                self.layout.prop(settings, prop)
            receiver = _live.get("receiver")
            if receiver is None:
                self.layout.operator("facegraph.live_start")
            else:
                self.layout.label(text=f"listening on {receiver.port}: {receiver.frames} frames, {receiver.bad} bad")
                self.layout.operator("facegraph.live_stop")

    return Settings, Start, Stop, Panel


def register() -> None:
    import bpy

    _live["classes"] = _classes()
    for cls in _live["classes"]:
        bpy.utils.register_class(cls)
    bpy.types.Scene.facegraph_live = bpy.props.PointerProperty(type=_live["classes"][0])


def unregister() -> None:
    import bpy

    stop()
    if bpy.app.timers.is_registered(step):
        bpy.app.timers.unregister(step)
    del bpy.types.Scene.facegraph_live
    for cls in reversed(_live.pop("classes", ())):
        bpy.utils.unregister_class(cls)
