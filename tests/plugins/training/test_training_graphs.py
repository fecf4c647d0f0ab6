"""The graphs that use the trained sample mapper run: webcam_rig_vmc.yaml (camera swapped for a rig
render, a UDP socket as the VMC receiver) and video_to_maya.yaml (a video of rig renders, the fake Maya port)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_message import OscMessage

from facegraph.engine import build_graph
from facegraph.engine.spec import apply_overrides, load_spec
from facegraph.plugins.rigs.render import Renderer
from facegraph.plugins.rigs.rig import load_rig
from tests.fakes.maya_server import FakeMayaServer
from tests.fakes.osc_receiver import datagrams
from tests.support import FACS50, REPO
from tests.support.face import model_ready, webcam_spec


@pytest.fixture(scope="module", autouse=True)
def model():
    return model_ready()


def render(weights: dict[str, float], size: int = 256) -> np.ndarray:
    rig = load_rig(FACS50)
    return Renderer.for_rig(rig, size).render(rig.weights_vector(weights))


def test_webcam_rig_vmc_sends_the_rig_weights(tmp_path, monkeypatch, udp):
    monkeypatch.chdir(REPO)  # the mapper path is relative to the repository
    image = tmp_path / "jaw.png"
    cv2.imwrite(str(image), render({"AU27": 1.0}))
    spec = webcam_spec("webcam_rig_vmc.yaml", 10, image)
    assert [n.type for n in spec.nodes][3:6] == ["mapper.mlp", "filter.one_euro", "filter.hold"]
    neutral = tmp_path / "neutral.png"
    cv2.imwrite(str(neutral), render({}))     # renders of the rig are read against the rig's neutral
    apply_overrides(spec, [f"osc.port={udp.getsockname()[1]}", f"expr.neutral_image={neutral}"])
    result = build_graph(spec).run()
    assert result.exit_code == 0, result.message
    values: dict[str, list[float]] = {}
    for data in datagrams(udp):
        for item in OscBundle(data):
            if isinstance(item, OscMessage) and item.address == "/VMC/Ext/Blend/Val":
                values.setdefault(item.params[0], []).append(item.params[1])
    names = load_rig(FACS50).names
    assert set(values) == set(names)                                   # the rig's names, not ARKit's
    last = {n: v[-1] for n, v in values.items()}
    assert last["AU27"] > 0.3                                          # the mouth-stretch (jaw open) render reads as such
    assert last["AU27"] == max(last.values())
    assert result.stats.nodes["rig"].errors == 0


def test_video_to_maya_keys_every_frame(tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)
    clip = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(clip), cv2.VideoWriter_fourcc(*"MJPG"), 25, (256, 256))
    for i in range(8):
        writer.write(render({"AU27": i / 7}))
    writer.release()
    names = load_rig(FACS50).names
    with FakeMayaServer({"facs50_blendShape": list(names)}) as maya:
        spec = load_spec(REPO / "graphs" / "video_to_maya.yaml")
        assert spec.node("maya").config["blendshape"] == "facs50_blendShape"
        neutral = tmp_path / "neutral.png"
        cv2.imwrite(str(neutral), render({}))
        apply_overrides(spec, [f"src.path={clip}", f"maya.port={maya.port}", f"expr.neutral_image={neutral}"])
        result = build_graph(spec).run()
        keys = list(maya.cmds.keys)
    assert result.exit_code == 0, result.message
    assert sorted({k[2] for k in keys}) == [float(f) for f in range(1, 9)]   # frames 1..8
    assert {k[1] for k in keys} == set(names)
    jaw = [k[3] for k in sorted(keys, key=lambda k: k[2]) if k[1] == "AU27"]
    assert jaw[-1] > jaw[0] + 0.2                                        # the jaw opens over the clip


def test_the_committed_mapper_fits_the_committed_rig():
    import json

    from facegraph.plugins.face.regressor_appearance import LOOK_NAMES, SET_NAME
    from facegraph.plugins.face.regressor_geometry import OFFSET_NAMES
    from facegraph.plugins.mappers.mapper_files import load_onnx_mapper

    folder = FACS50.parent
    mapper = load_onnx_mapper(folder / "mapper.onnx")
    assert mapper.output_names == load_rig(FACS50).names                 # retrain after renaming shapes
    assert mapper.input_names == OFFSET_NAMES + LOOK_NAMES and mapper.regressor == SET_NAME   # offsets + appearance
    report = json.loads((folder / "report.json").read_text())
    assert report["rig"] == "facs50" and report["samples"]["requested"] == 20000
    assert report["regressor"] == "regressor.appearance" and "yaw_over_10" in report["held_out"]["by_condition"]
    assert report["people"]["strength"] == 1.0 and report["performers"]["samples"] > 0   # trained on varied people
    assert report["held_out"]["mae"] <= 0.05 and report["held_out"]["mae"] < report["held_out"]["baseline_zeros_mae"]
