"""filter.calibrate: the maths, capture -> file -> load by name, mismatches, OSC trigger."""

import json
import time

import numpy as np
import pytest
from pythonosc.udp_client import SimpleUDPClient

from facegraph.engine import GraphError, Packet
from facegraph.engine.runtime import StartError
from facegraph.plugins.calibration import store as store
from facegraph.plugins.filters.calibrate import CalibrateFilter, Calibrator
from facegraph.engine.testing import open_node, run_node, stamped

from tests.support.filters import expression, filter_graph, pose, weights


def test_calibrator_maps_neutral_to_zero_and_observed_range_to_one():
    cal = store.Calibration("x", ("a", "b", "c"), (0.2, 0.1, 0.0), (0.7, 0.12, 0.0))
    mapper = Calibrator(cal, ("c", "a", "b"), min_range=0.05, clamp=True)     # the stream's order differs
    out = mapper(np.array([0.5, 0.45, 0.55]))
    assert out == pytest.approx([0.5, 0.5, 0.5])   # c: nominal top 1; a: (0.45-0.2)/0.5; b: moved < min_range
    assert mapper(np.array([0.0, 0.1, 0.0])).tolist() == [0.0, 0.0, 0.0]         # below neutral clamps to 0
    assert mapper(np.array([1.0, 0.9, 1.0])).tolist() == [1.0, 1.0, 1.0]
    signed = Calibrator(cal, ("a", "b", "c"), 0.05, clamp=False)
    assert signed(np.array([-0.3, 0.2, -0.5])) == pytest.approx([-1.0, 0.1, -0.5])  # unmoved: offset only


def graph_run(tmp_path, config, values):
    return run_node("filter.calibrate", {"dir": str(tmp_path), **config}, stamped(values))


def test_capture_saves_then_a_later_run_loads_it_by_name(tmp_path):
    neutral = [weights({"a": 0.2 + d, "b": 0.1 - d}) for d in (-0.01, 0.0, 0.01)]
    extremes = [weights({"a": 0.7, "b": 0.1}), weights({"a": 0.5, "b": 0.6})]
    after = [weights({"a": 0.45, "b": 0.35})]
    run = graph_run(tmp_path, {"name": "alice", "capture": True, "frames": 3, "range_frames": 2},
                            neutral + extremes + after)
    assert run.exit_code == 0
    assert run.packets[0].value.as_dict() == pytest.approx({"a": 0.19, "b": 0.11})          # raw while capturing
    assert run.packets[-1].value.as_dict() == pytest.approx({"a": 0.5, "b": 0.5})            # calibrated after
    saved = json.loads((tmp_path / "alice.json").read_text())
    assert saved["names"] == ["a", "b"] and saved["frames"] == 3 and saved["stream"] == "Weights"
    assert saved["neutral"] == pytest.approx([0.2, 0.1]) and saved["max"] == pytest.approx([0.7, 0.6])
    # the default (auto) uses the saved calibration from the first packet on
    out = graph_run(tmp_path, {"name": "alice"}, after).packets
    assert out[0].value.as_dict() == pytest.approx({"a": 0.5, "b": 0.5})
    out = graph_run(tmp_path, {"name": "alice", "capture": False}, after).packets
    assert out[0].value.as_dict() == pytest.approx({"a": 0.5, "b": 0.5})


def test_auto_captures_when_nothing_is_saved_and_default_folder_is_the_data_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("FACEGRAPH_DATA_DIR", str(tmp_path / "data"))
    out = run_node("filter.calibrate", {"frames": 2}, stamped([weights({"a": 0.2})] * 2 + [weights({"a": 0.6})])).packets
    assert (tmp_path / "data" / "calibrations" / "default.json").exists()
    assert out[-1].value.values[0] == pytest.approx(0.5)                             # (0.6-0.2)/(1-0.2)


def test_names_that_do_not_match_stop_the_graph_with_one_clear_line(tmp_path):
    store.save(store.Calibration("bob", ("a", "b"), (0.1, 0.1), (1.0, 1.0)), tmp_path)
    run = graph_run(tmp_path, {"name": "bob"}, [weights({"a": 0.5, "c": 0.5})])
    assert run.exit_code == 1 and run.packets == []
    assert "node 'node' (filter.calibrate): calibration 'bob'" in run.message
    assert "the stream has 1 name(s) it lacks: c" in run.message
    assert "it has 1 name(s) the stream lacks: b" in run.message
    assert "--set node.capture=true" in run.message and "\n" not in run.message


def test_missing_or_broken_files_fail_at_start(tmp_path):
    with pytest.raises(StartError, match=r"no saved calibration 'nobody' .* --set node.capture=true"):
        graph_run(tmp_path, {"name": "nobody", "capture": False}, [weights({"a": 0.5})])
    (tmp_path / "broken.json").write_text("{not json")
    with pytest.raises(StartError, match="broken.json is unreadable"):
        graph_run(tmp_path, {"name": "broken"}, [weights({"a": 0.5})])
    (tmp_path / "odd.json").write_text(json.dumps({"format": store.FORMAT, "names": ["a"], "neutral": [0.1],
                                                   "max": [float("nan")]}))
    with pytest.raises(StartError, match="finite numbers"):
        graph_run(tmp_path, {"name": "odd"}, [weights({"a": 0.5})])


@pytest.mark.parametrize("config, message", [
    ({"name": "../etc/x"}, "config 'name': expected a name of letters"),
    ({"capture": "yes"}, "config 'capture': expected one of True, False, auto"),
    ({"osc_address": "calibrate"}, "config 'osc_address': expected an OSC address"),
])
def test_config_errors(config, message):
    with pytest.raises(GraphError, match=message):
        filter_graph("filter.calibrate", config, "cal")


def test_expression_calibrates_every_face_and_keeps_pose(tmp_path):
    head = pose(yaw=12.0)
    values = [expression({"jawOpen": 0.2}, head)] * 2 + [expression({"jawOpen": 0.6}, head)]
    out = graph_run(tmp_path, {"frames": 2}, values).packets
    face = out[-1].value.faces[0]
    assert face.values[0] == pytest.approx(0.5) and face.pose.yaw == pytest.approx(12.0)
    assert json.loads((tmp_path / "default.json").read_text())["stream"] == "Expression[test]"


def test_osc_message_on_the_local_port_starts_a_new_capture(tmp_path):
    store.save(store.Calibration("default", ("a",), (0.0,), (1.0,)), tmp_path)
    node, _ = open_node(CalibrateFilter, {"dir": str(tmp_path), "frames": 2, "osc_port": 0}, "live")
    try:
        assert node.trigger.listener.server.server_address[0] == "127.0.0.1"
        packet = lambda v, seq: {"in": Packet(weights({"a": v}), seq, seq / 30, "src")}  # noqa: E731
        assert node.process(packet(0.3, 0)).values[0] == pytest.approx(0.3)           # saved: neutral 0
        SimpleUDPClient("127.0.0.1", node.trigger.port).send_message("/facegraph/calibrate", [])
        deadline = time.monotonic() + 5.0
        while not node.trigger.event.is_set() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert node.trigger.event.is_set()
        node.process(packet(0.3, 1))
        node.process(packet(0.3, 2))                                                   # 2 frames captured
        assert node.process(packet(0.65, 3)).values[0] == pytest.approx(0.5)           # (0.65-0.3)/0.7
        assert json.loads((tmp_path / "default.json").read_text())["neutral"] == pytest.approx([0.3])
    finally:
        node.close()


def test_calibration_names_cannot_leave_the_folder_or_end_in_a_newline():
    from facegraph.plugins.calibration.store import check_name

    assert check_name("stage-left_2") is None
    for bad in ("../x", "a/b", "default\n", ".hidden", ""):
        assert check_name(bad) is not None, bad
