"""sink.blender against real Blender (bpy 4.5 LTS): a take keyed into a .blend reopens with the keys and values
it was sent, into the user's character (a .blend made here with shape keys) or a new scene; bad input is one line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from facegraph.engine import build_graph
from facegraph.engine.errors import FacegraphError, GraphError

NAMES = ["jawOpen", "eyeBlinkLeft", "mouthSmileLeft", "browInnerUp"]

CHARACTER = """
import bpy
bpy.ops.wm.read_factory_settings(use_empty=True)
mesh = bpy.data.meshes.new("FaceMesh")
mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 0, 1), (1, 0, 1)], [], [(0, 1, 3), (0, 3, 2)])
face = bpy.data.objects.new("Face", mesh)
bpy.context.scene.collection.objects.link(face)
face.shape_key_add(name="Basis", from_mix=False)
for name in ("jawOpen", "Blink_L", "browInnerUp"):
    key = face.shape_key_add(name=name, from_mix=False)
    key.data[3].co = (1, 0, 1.5)
head = bpy.data.objects.new("Head", None)
bpy.context.scene.collection.objects.link(head)
bpy.ops.wm.save_as_mainfile(filepath=args[0])
"""

READ_BACK = """
import bpy, json
bpy.ops.wm.open_mainfile(filepath=args[0])
out = {"objects": sorted(o.name for o in bpy.data.objects), "fps": bpy.context.scene.render.fps,
       "range": [bpy.context.scene.frame_start, bpy.context.scene.frame_end], "keys": {}, "head": None}
face = bpy.data.objects[args[1]]
action = face.data.shape_keys.animation_data.action
for fcurve in action.fcurves:
    name = fcurve.data_path.split('"')[1]
    out["keys"][name] = [list(p.co) for p in fcurve.keyframe_points]
head = bpy.data.objects.get("Head")
if head is not None and head.animation_data is not None:
    out["head"] = [[list(p.co) for p in head.animation_data.action.fcurves.find("rotation_quaternion", index=i).keyframe_points]
                   for i in range(4)]
print("RESULT" + json.dumps(out))
"""


def read_back(bpy_run, path, obj="Face") -> dict:
    line = next(line for line in bpy_run(READ_BACK, str(path), obj).splitlines() if line.startswith("RESULT"))
    return json.loads(line[len("RESULT"):])


def take_graph(out, log=None, **config) -> dict:
    return {"version": 1, "mode": "offline", "nodes": [
        {"id": "sine", "type": "source.sine", "config": {"names": NAMES, "fps": 0, "count": 40}},
        {"id": "bl", "type": "sink.blender", "inputs": {"weights": "sine.weights"}, "config": {"path": str(out), **config}},
        {"id": "log", "type": "sink.jsonl", "inputs": {"in": "sine.weights"},
         "config": {"path": str(log or out.with_suffix(".jsonl"))}}]}


def test_a_take_is_keyed_onto_the_characters_shape_keys_with_the_values_it_was_sent(bpy_run, tmp_path):
    character = tmp_path / "character.blend"
    bpy_run(CHARACTER, str(character))
    before = character.read_bytes()
    out = tmp_path / "takes" / "take.blend"
    result = build_graph(take_graph(out, tmp_path / "take.jsonl", template=str(character),
                                    keys={"eyeBlinkLeft": "Blink_L"}, fps=24)).run()
    assert result.exit_code == 0, result.message
    assert character.read_bytes() == before                          # the user's file is copied, never changed
    sent = [json.loads(line)["value"] for line in (tmp_path / "take.jsonl").read_text().splitlines()]
    got = read_back(bpy_run, out)
    assert got["fps"] == 24 and got["range"] == [1, 40] and "Head" in got["objects"]
    assert sorted(got["keys"]) == ["Blink_L", "browInnerUp", "jawOpen"]   # mouthSmileLeft has no shape key
    for weight, key in (("jawOpen", "jawOpen"), ("eyeBlinkLeft", "Blink_L"), ("browInnerUp", "browInnerUp")):
        frames, values = np.array(got["keys"][key]).T
        assert frames.tolist() == list(range(1, 41))
        assert values == pytest.approx([row[weight] for row in sent], abs=1e-6)


def test_without_a_template_a_new_scene_gets_a_placeholder_with_every_key(bpy_run, tmp_path):
    out = tmp_path / "new.blend"
    assert build_graph(take_graph(out, object="Puppet")).run().exit_code == 0
    got = read_back(bpy_run, out, "Puppet")
    assert sorted(got["keys"]) == sorted(NAMES) and got["objects"] == ["Puppet"] and got["fps"] == 30


def test_the_head_pose_is_keyed_as_quaternions_turning_about_blenders_up_axis(bpy_run, tmp_path):
    from facegraph.engine.testing import TESTING_TYPES, source
    from facegraph.values.face import Pose
    from facegraph.values.weights import Weights

    character = tmp_path / "character.blend"
    bpy_run(CHARACTER, str(character))
    turned = []
    for yaw in (0.0, 20.0):   # + yaw: toward the subject's left, a rotation about facegraph's +y (up)
        a = np.radians(yaw)
        rotation = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
        turned.append(Weights(("jawOpen",), [0.5], pose=Pose(rotation, [0, 0, -50], yaw, 0.0, 0.0)))
    out = tmp_path / "head.blend"
    spec = {"version": 1, "mode": "offline", "nodes": [
        source("src", turned, "Weights"),
        {"id": "bl", "type": "sink.blender", "inputs": {"weights": "src.out"},
         "config": {"path": str(out), "template": str(character), "head": "Head"}}]}
    assert build_graph(spec, extra_types=TESTING_TYPES).run().exit_code == 0
    w, x, y, z = (np.array(channel)[:, 1] for channel in read_back(bpy_run, out)["head"])
    assert w[0] == pytest.approx(1, abs=1e-6) and abs(z[0]) < 1e-6
    assert 2 * np.degrees(np.arctan2(z[1], w[1])) == pytest.approx(20, abs=1e-3)   # about Blender's +Z (up)
    assert abs(x[1]) < 1e-6 and abs(y[1]) < 1e-6


def test_a_large_take_keys_fast_enough_to_use(bpy_run, tmp_path):
    """10,000 frames x 52 keys in one Blender run (seconds; timed in docs/blender.md, not asserted)."""
    from facegraph.values.arkit import NAMES as ARKIT

    out = tmp_path / "long.blend"
    spec = {"version": 1, "mode": "offline", "nodes": [
        {"id": "sine", "type": "source.sine", "config": {"names": list(ARKIT[1:]) + ["tongueOut"], "fps": 0, "count": 10000}},
        {"id": "bl", "type": "sink.blender", "inputs": {"weights": "sine.weights"}, "config": {"path": str(out)}}]}
    assert build_graph(spec).run().exit_code == 0
    counts = bpy_run("import bpy\nbpy.ops.wm.open_mainfile(filepath=args[0])\n"
                     "a = bpy.data.objects['Face'].data.shape_keys.animation_data.action\n"
                     "print('COUNTS', len(a.fcurves), {len(f.keyframe_points) for f in a.fcurves})", str(out))
    assert "COUNTS 52 {10000}" in counts


def test_bad_input_is_one_line_naming_what_was_wrong(bpy_run, tmp_path):
    character = tmp_path / "character.blend"
    bpy_run(CHARACTER, str(character))
    result = build_graph(take_graph(tmp_path / "a.blend", template=str(character), object="Body")).run()
    assert result.exit_code != 0 and "no object 'Body' (objects: Face, Head)" in result.message
    junk = tmp_path / "junk.blend"
    junk.write_bytes(b"not a blend file")
    result = build_graph(take_graph(tmp_path / "b.blend", template=str(junk))).run()
    assert result.exit_code != 0 and "junk.blend: not a .blend Blender can open" in result.message
    with pytest.raises(GraphError, match="config 'path': expected a .blend file"):
        build_graph(take_graph(tmp_path / "take.csv"))
    (tmp_path / "exists.blend").write_bytes(b"x")
    with pytest.raises(FacegraphError, match="exists.blend exists; refusing to overwrite it"):
        build_graph(take_graph(tmp_path / "exists.blend")).run()
