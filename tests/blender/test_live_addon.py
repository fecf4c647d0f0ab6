"""The live add-on inside real Blender (bpy): registered, started from its panel's operator, it receives a real
facegraph graph's OSC (sink.osc, VMC and ARKit layouts) and the shape keys end at the values last sent.

Blender's timers need its event loop, which a headless bpy has not, so the test calls the timer's
`step()` itself, as the timer would, until the sender is done.
"""

from __future__ import annotations

import json
import subprocess

import pytest

from facegraph.engine import build_graph
from facegraph.plugins.blender.addon_command import ADDON
from facegraph.plugins.blender.live_addon import OscError, parse

INSIDE_BLENDER = """
import bpy, importlib.util, json, sys, time
spec = importlib.util.spec_from_file_location("facegraph_live", args[0])
addon = importlib.util.module_from_spec(spec); spec.loader.exec_module(addon)
bpy.ops.wm.read_factory_settings(use_empty=True)
addon.register()
mesh = bpy.data.meshes.new("FaceMesh")
mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 0, 1)], [], [(0, 1, 2)])
face = bpy.data.objects.new("Face", mesh)
bpy.context.scene.collection.objects.link(face)
face.shape_key_add(name="Basis", from_mix=False)
for name in ("jawOpen", "Blink_L"):
    face.shape_key_add(name=name, from_mix=False)
settings = bpy.context.scene.facegraph_live
settings.port, settings.layout, settings.object_name = 0, args[1], "Face"
settings.name_map = json.dumps({"eyeBlinkLeft": "Blink_L"})
assert bpy.ops.facegraph.live_start() == {"FINISHED"}
receiver = addon._live["receiver"]
print("READY", receiver.port, flush=True)
deadline = time.time() + 30
while receiver.frames < int(args[2]) and time.time() < deadline:
    addon.step()
    time.sleep(0.002)
addon.step()
blocks = face.data.shape_keys.key_blocks
print("RESULT" + json.dumps({"frames": receiver.frames, "bad": receiver.bad,
                            "values": {b.name: b.value for b in blocks}}), flush=True)
bpy.ops.facegraph.live_stop()
addon.unregister()
"""


def run_live(blender, bpy_script, layout: str, frames: int, tmp_path) -> tuple[dict, dict]:
    from facegraph.plugins.blender.runtime import command

    command_line = command(blender, bpy_script(INSIDE_BLENDER), str(ADDON), layout, str(frames))
    blender_side = subprocess.Popen(command_line, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        port = None
        for line in blender_side.stdout:
            if line.startswith("READY"):
                port = int(line.split()[1])
                break
        assert port, blender_side.stderr.read()[-2000:]
        sent = tmp_path / f"{layout}.jsonl"
        spec = {"version": 1, "mode": "live", "nodes": [
            {"id": "sine", "type": "source.sine", "config": {"names": ["jawOpen", "eyeBlinkLeft"], "fps": 60,
                                                              "count": frames}},
            {"id": "osc", "type": "sink.osc", "inputs": {"weights": {"from": "sine.weights", "policy": "block"}},
             "config": {"port": port, "protocol": layout, "status": False, "head": False, "eyes": False}},
            {"id": "log", "type": "sink.jsonl", "inputs": {"in": {"from": "sine.weights", "policy": "block"}},
             "config": {"path": str(sent)}}]}
        assert build_graph(spec).run().exit_code == 0
        out, err = blender_side.communicate(timeout=60)
    finally:
        if blender_side.poll() is None:
            blender_side.kill()
    assert blender_side.returncode == 0, err[-3000:]
    result = json.loads(next(line for line in out.splitlines() if line.startswith("RESULT"))[len("RESULT"):])
    last = json.loads(sent.read_text().splitlines()[-1])["value"]
    return result, last


@pytest.mark.parametrize("layout", ["vmc", "arkit"])
def test_the_addon_follows_a_live_graph_to_its_last_frame(blender, bpy_script, tmp_path, layout):
    result, last = run_live(blender, bpy_script, layout, 40, tmp_path)
    assert result["frames"] >= 30 and result["bad"] == 0   # UDP on loopback: all or nearly all 40 frames
    assert result["values"]["jawOpen"] == pytest.approx(last["jawOpen"], abs=1e-6)
    assert result["values"]["Blink_L"] == pytest.approx(last["eyeBlinkLeft"], abs=1e-6)   # through the name map


def test_the_osc_reader_refuses_malformed_datagrams_in_one_exception_type():
    from facegraph.plugins.sinks.osc import message

    assert parse(message("/VMC/Ext/Blend/Val", "jawOpen", 0.5)) == [("/VMC/Ext/Blend/Val", ["jawOpen", 0.5])]
    for bad in (b"no slash\0\0\0\0", b"/a\0\0,f\0\0\0\0", b"#bundle\0" + b"\0" * 8 + b"\x7f\xff\xff\xff",
                b"/" + b"x" * 300, b"/a\0\0,q\0\0"):
        with pytest.raises(OscError):
            parse(bad)
