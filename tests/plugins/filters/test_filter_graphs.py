"""The graphs of the filters run end to end: image_to_animation.yaml (CSV + fake Maya) and webcam_vmc.yaml
(its camera swapped for the sample portrait, a UDP socket as the VMC receiver)."""

from __future__ import annotations

import csv

import pytest
from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_message import OscMessage

from facegraph.engine import build_graph, load_graph
from facegraph.engine.spec import apply_overrides, load_spec
from tests.fakes.maya_server import FakeMayaServer
from tests.fakes.osc_receiver import datagrams
from tests.support import REPO
from tests.support.face import model_ready, webcam_spec


@pytest.fixture(scope="module", autouse=True)
def model():
    return model_ready()


def rig_names():
    from facegraph.plugins.mappers.rename import PRESETS

    assert load_spec(REPO / "graphs" / "image_to_animation.yaml").node("rig").config == {"preset": "arkit"}
    return list(PRESETS["arkit"].values())


def test_image_to_animation_writes_a_take_and_keys_maya(tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)  # the sample image path is relative to the repository
    names = rig_names()
    take = tmp_path / "take.csv"
    with FakeMayaServer({"blendShape1": names}) as maya:
        result = load_graph(REPO / "graphs" / "image_to_animation.yaml",
                            [f"take.path={take}", f"maya.port={maya.port}"]).run()
        keys = list(maya.cmds.keys)
    assert result.exit_code == 0, result.message
    rows = list(csv.DictReader(take.open()))
    assert len(rows) == round(2.5 * 24) == 60                       # (attack + hold + release) x fps
    smile = [float(r["mouthSmileLeft"]) for r in rows]
    assert smile[0] == 0.0 and smile[-1] == 0.0                      # neutral first and last
    peak = max(smile)
    assert peak > 0.2 and smile[24] == peak                          # the peak at attack x fps
    assert all(b > a for a, b in zip(smile[:24], smile[1:25]))       # rising
    frames = sorted({k[2] for k in keys})
    assert frames == [float(f) for f in range(1, 61)]                # keyed on frames 1..60
    key24 = {k[1]: k[3] for k in keys if k[2] == 25.0}
    assert key24["mouthSmileLeft"] == pytest.approx(peak, abs=1e-4)


def test_webcam_vmc_calibrates_smooths_holds_and_sends_vmc(tmp_path, udp):
    spec = webcam_spec("webcam_vmc.yaml", 12)
    assert [n.type for n in spec.nodes][3:6] == ["filter.calibrate", "filter.one_euro", "filter.hold"]
    apply_overrides(spec, [f"osc.port={udp.getsockname()[1]}", f"cal.dir={tmp_path}", "cal.osc_port=0",
                           "cal.frames=5"])
    result = build_graph(spec).run()
    assert result.exit_code == 0, result.message
    assert (tmp_path / "default.json").exists()                      # the first run captured a neutral
    values = []
    for data in datagrams(udp):
        bundle = OscBundle(data)
        for item in bundle:
            if isinstance(item, OscMessage) and item.address == "/VMC/Ext/Blend/Val" and \
                    item.params[0] == "mouthSmileLeft":
                values.append(item.params[1])
    assert len(values) >= 8
    # the same image every frame: after calibrating on it, it *is* the neutral face
    assert values[-1] == pytest.approx(0.0, abs=1e-3)
    stats = result.stats.nodes
    assert stats["cal"].errors == stats["smooth"].errors == stats["hold"].errors == 0
