"""sink.vtubestudio against a fake VTube Studio that checks the public API's message schema."""

import json
import logging
import math
import os
import socket
import sys
import threading
import time

import numpy as np
import pytest

from facegraph.engine import build_graph
from facegraph.engine.errors import GraphError
from facegraph.values.face import Gaze, Pose
from facegraph.engine.testing import TESTING_TYPES, source
from facegraph.values.weights import Weights
from facegraph.values.pose import vector_to_rotation
from facegraph.plugins.sinks.vtubestudio import PARAMETERS, REST, ScoreReader, parameters
from tests.fakes.vtubestudio_server import FakeVTubeStudio
from tests.support import ARKIT, free_port



def pose(yaw=0.0, pitch=0.0, roll=0.0, t=(0.0, 0.0, -50.0)):
    return Pose(vector_to_rotation(np.zeros(3)), np.array(t, np.float32), yaw, pitch, roll)


def weights(scores=None, face=True, p=None, g=None):
    values = dict.fromkeys(ARKIT, 0.0)
    values.update(scores or {})
    return Weights(tuple(values), np.fromiter(values.values(), np.float32), face, pose=p, gaze=g)


def params(w):
    return parameters(w, ScoreReader()(w))


def vts_graph(items, tmp_path, port, fps=60.0, mode="live", **config):
    spec = {"version": 1, "mode": mode, "nodes": [
        source("src", items, "Weights", fps),
        {"id": "vts", "type": "sink.vtubestudio", "inputs": {"weights": "src.out"},
         "config": {"port": port, "token_file": str(tmp_path / "token.json"), "retry_max": 0.2, **config}}]}
    return build_graph(spec, extra_types=TESTING_TYPES)


def live_frames(n):
    return [weights({"jawOpen": 0.5}, p=pose(yaw=10.0)) for _ in range(n)]


@pytest.fixture
def vts():
    server = FakeVTubeStudio().start()
    yield server
    server.stop()


# --- the parameters ----------------------------------------------------------------------------------
def test_parameters_follow_the_documented_formulas():
    w = weights({"jawOpen": 0.6, "mouthClose": 0.1, "mouthSmileLeft": 0.8, "mouthSmileRight": 0.6,
                 "mouthFrownLeft": 0.2, "eyeBlinkLeft": 0.75, "eyeWideRight": 0.4, "browInnerUp": 0.2,
                 "browOuterUpLeft": 0.6, "browDownRight": 0.4, "cheekPuff": 0.3, "mouthLeft": 0.25},
                p=pose(yaw=12.0, pitch=6.0, roll=-4.0, t=(3.0, -2.0, -45.0)), g=Gaze(15.0, 5.0, -6.0, -12.5))
    face, v = params(w)
    assert face is True and tuple(v) == PARAMETERS
    expected = {"FaceAngleX": 12.0, "FaceAngleY": -6.0, "FaceAngleZ": 4.0, "FacePositionX": 3.0,
                "FacePositionY": -2.0, "FacePositionZ": 5.0, "MouthOpen": 0.5, "MouthSmile": 0.5 + 0.5 * (0.7 - 0.1),
                "MouthX": 0.25, "EyeOpenLeft": 0.25, "EyeOpenRight": 1.0, "EyeLeftX": 0.5, "EyeLeftY": -0.2,
                "EyeRightX": -0.2, "EyeRightY": 0.5, "BrowLeftY": 0.8, "BrowRightY": 0.5 + 0.5 * (0.2 - 0.4),
                "Brows": 0.5 + 0.25 * (0.6 - 0.2), "CheekPuff": 0.3}
    for name, value in expected.items():
        assert v[name] == pytest.approx(value, abs=1e-5), name


def test_parameters_are_clamped_to_vtube_studios_ranges():
    w = weights({"jawOpen": 1.0, "eyeWideLeft": 1.0, "mouthSmileLeft": 1.0, "mouthSmileRight": 1.0},
                p=pose(yaw=70.0, pitch=-50.0, roll=120.0, t=(40.0, 0.0, -10.0)), g=Gaze(60.0, 0.0, -60.0, 0.0))
    _, v = params(w)
    assert (v["FaceAngleX"], v["FaceAngleY"], v["FaceAngleZ"]) == (30.0, 30.0, -90.0)
    assert (v["FacePositionX"], v["FacePositionZ"], v["EyeOpenLeft"], v["MouthSmile"]) == (10.0, 10.0, 1.0, 1.0)
    assert (v["EyeLeftX"], v["EyeRightX"]) == (1.0, -1.0)


def test_case_insensitive_names_and_missing_names_read_zero():
    w = Weights(("JawOpen", "EyeBlinkRight"), np.array([0.4, 1.0], np.float32))
    face, v = params(w)
    assert face and v["MouthOpen"] == pytest.approx(0.4) and v["EyeOpenRight"] == 0.0
    assert v["EyeOpenLeft"] == 1.0 and v["FaceAngleX"] == 0.0


@pytest.mark.parametrize("w", [
    weights({"jawOpen": math.nan}, p=pose()),
    weights(p=pose(yaw=math.nan)),
    weights(p=pose(), g=Gaze(math.nan, 0.0, 0.0, 0.0)),
    weights({"jawOpen": 0.7}, face=False),
], ids=["nan-score", "nan-pose", "nan-gaze", "no-face"])
def test_nan_or_no_face_goes_out_as_no_face_at_rest(w):
    face, v = params(w)
    assert face is False and v == REST and all(math.isfinite(x) for x in v.values())


@pytest.mark.parametrize("config,field", [
    ({"plugin_name": "ab"}, "plugin_name"), ({"plugin_name": "x" * 33}, "plugin_name"),
    ({"plugin_developer": "dév"}, "plugin_developer"), ({"host": "a/b"}, "host"), ({"retry_max": 0}, "retry_max"),
    ({"token": "abc"}, "token")])
def test_bad_config_is_refused_at_validation(tmp_path, config, field):
    with pytest.raises(GraphError) as err:
        vts_graph([], tmp_path, 8001, **config)
    assert field in str(err.value)


# --- against the fake VTube Studio --------------------------------------------------------------------
def test_token_requested_once_stored_0600_then_reused(vts, tmp_path):
    graph = vts_graph(live_frames(60), tmp_path, vts.port)
    result = graph.run()
    assert result.exit_code == 0 and result.stats.nodes["vts"].errors == 0
    assert vts.violations == []
    assert vts.token_requests == 1 and vts.count("AuthenticationRequest") == 1
    stored = json.loads((tmp_path / "token.json").read_text())
    assert stored["authenticationToken"] in vts.tokens and stored["pluginName"] == "facegraph"
    if sys.platform != "win32":
        assert (os.stat(tmp_path / "token.json").st_mode & 0o777) == 0o600
    node = graph.nodes["vts"]
    assert len(vts.injections) == node.sent > 30 and node.sent + node.dropped == 60
    data = vts.injections[-1]
    assert data["faceFound"] is True and data["mode"] == "set"
    values = {p["id"]: p["value"] for p in data["parameterValues"]}
    assert set(values) == set(PARAMETERS) and values["FaceAngleX"] == 10.0 and values["MouthOpen"] == 0.5
    # the next run authenticates with the stored token: no new popup for the user
    assert vts_graph(live_frames(10), tmp_path, vts.port).run().exit_code == 0
    assert vts.token_requests == 1 and vts.count("AuthenticationRequest") == 2 and vts.violations == []


def test_no_face_frames_send_face_found_false(vts, tmp_path):
    items = [weights(face=False), weights({"jawOpen": math.nan}, p=pose())]
    graph = vts_graph(items, tmp_path, vts.port, fps=10.0)
    assert graph.run().exit_code == 0
    assert vts.violations == [] and len(vts.injections) == 2
    assert all(d["faceFound"] is False for d in vts.injections)


@pytest.mark.parametrize("answer", ["false", "error"])
def test_a_wrong_stored_token_is_replaced_by_a_new_one(tmp_path, caplog, answer):
    """VTube Studio answers a stale token with authenticated false (its README), or an APIError."""
    (tmp_path / "token.json").write_text(json.dumps({"pluginName": "facegraph", "pluginDeveloper": "facegraph",
                                                     "authenticationToken": "not-a-token"}))
    with FakeVTubeStudio(wrong_token=answer) as vts, caplog.at_level(logging.WARNING, logger="facegraph"):
        graph = vts_graph(live_frames(30), tmp_path, vts.port)
        assert graph.run().exit_code == 0
    assert vts.token_requests == 1 and vts.count("AuthenticationRequest") == 2
    assert json.loads((tmp_path / "token.json").read_text())["authenticationToken"] in vts.tokens
    assert len(vts.injections) > 0 and vts.violations == []
    assert any("no longer valid" in r.getMessage() for r in caplog.records)


def test_revoked_access_mid_run_reauthenticates_with_a_new_token(vts, tmp_path):
    graph = vts_graph(live_frames(120), tmp_path, vts.port)
    threading.Timer(0.6, vts.revoke).start()
    assert graph.run().exit_code == 0
    assert vts.token_requests == 2  # the first run's token, then one after the revocation
    assert vts.count("InjectParameterDataRequest") > len(vts.injections)  # the refused one(s)
    before = vts.injections[:]
    assert len(before) > 0 and graph.nodes["vts"].api_errors >= 1
    stored = json.loads((tmp_path / "token.json").read_text())["authenticationToken"]
    assert stored in vts.tokens  # the new token


def test_vtube_studio_restart_mid_run_is_survived(vts, tmp_path, caplog):
    graph = vts_graph(live_frames(180), tmp_path, vts.port)
    marks = {}

    def restart():
        marks["before"] = len(vts.injections)
        vts.restart(down_for=0.4)
        marks["restarted"] = time.monotonic()

    threading.Timer(1.0, restart).start()
    with caplog.at_level(logging.WARNING, logger="facegraph"):
        result = graph.run()
    assert result.exit_code == 0 and result.stats.seconds < 4.5  # the graph kept its 60 fps pace
    node = graph.nodes["vts"]
    assert node.reconnects == 1 and vts.connections_seen == 2
    assert len(vts.injections) > marks["before"] + 20  # it came back and kept sending
    # a request the fake accepted as it shut down has no answer: not counted as sent
    assert node.dropped > 0 and node.sent <= len(vts.injections) <= node.sent + 1
    assert vts.token_requests == 1 and vts.violations == []  # the stored token serves after the restart
    down = [r for r in caplog.records if "unavailable" in r.getMessage()]
    assert len(down) == 1  # one line per outage, no storm
    assert any("back after" in r.getMessage() for r in caplog.records)


def test_malformed_messages_are_logged_once_and_ignored(vts, tmp_path, caplog):
    graph = vts_graph(live_frames(60), tmp_path, vts.port)

    def garbage():
        for text in ("not json {", "not json {", '{"apiName": "Other", "messageType": "X", "requestID": "1"}'):
            vts.send_malformed(text)
            time.sleep(0.05)

    threading.Timer(0.3, garbage).start()
    with caplog.at_level(logging.WARNING, logger="facegraph"):
        assert graph.run().exit_code == 0
    node = graph.nodes["vts"]
    assert node.session.malformed == 3 and node.reconnects == 0
    assert len(vts.injections) == node.sent > 30
    logged = [r for r in caplog.records if "malformed" in r.getMessage()]
    assert len(logged) == 2  # one per kind: not JSON, wrong apiName


def test_no_vtube_studio_never_blocks_a_60_fps_graph(tmp_path, caplog):
    graph = vts_graph(live_frames(90), tmp_path, free_port(socket.SOCK_STREAM))
    with caplog.at_level(logging.WARNING, logger="facegraph"):
        result = graph.run()
    assert result.exit_code == 0 and result.stats.seconds < 2.5 and result.stats.nodes["vts"].errors == 0
    node = graph.nodes["vts"]
    assert node.sent == 0 and node.dropped == 90  # each frame counted, none lost silently
    down = [r.getMessage() for r in caplog.records if "unavailable" in r.getMessage()]
    assert len(down) == 1 and "Start API" in down[0]


def test_denied_access_sends_nothing_and_keeps_the_graph_alive(tmp_path):
    with FakeVTubeStudio(approve=False) as server:
        graph = vts_graph(live_frames(30), tmp_path, server.port)
        assert graph.run().exit_code == 0
    assert server.injections == [] and server.token_requests == 1  # one popup, not one per retry
    assert graph.nodes["vts"].dropped == 30 and not (tmp_path / "token.json").exists()


def test_a_slow_vtube_studio_gets_the_newest_frames_and_the_rest_are_counted(tmp_path):
    with FakeVTubeStudio(reply_delay=0.05) as server:  # answers about 20 requests a second
        items = [weights({"jawOpen": i / 120}, p=pose()) for i in range(120)]  # 2 s at 60 fps
        graph = vts_graph(items, tmp_path, server.port)
        result = graph.run()
    assert result.exit_code == 0 and result.stats.seconds < 3.0  # the graph kept its pace
    node = graph.nodes["vts"]
    assert 10 <= node.sent <= 60 and node.sent + node.dropped == 120
    assert server.violations == []
    opened = [next(p["value"] for p in d["parameterValues"] if p["id"] == "MouthOpen") for d in server.injections]
    assert opened == sorted(opened) and opened[-1] == pytest.approx(119 / 120, abs=1e-4)  # latest wins, last sent


def test_a_reply_nested_a_hundred_thousand_deep_is_malformed_not_the_senders_end(vts, tmp_path):
    graph = vts_graph(live_frames(60), tmp_path, vts.port)
    threading.Timer(0.3, lambda: vts.send_malformed("[" * 100_000 + "]" * 100_000)).start()
    assert graph.run().exit_code == 0
    node = graph.nodes["vts"]
    assert node.session.malformed == 1 and node._failed is None and len(vts.injections) == node.sent > 30


def test_a_token_file_that_cannot_be_written_is_logged_and_the_run_goes_on(vts, tmp_path, caplog):
    (tmp_path / "file").write_text("")
    graph = vts_graph(live_frames(40), tmp_path, vts.port, token_file=str(tmp_path / "file" / "token.json"))
    with caplog.at_level(logging.ERROR, logger="facegraph"):
        assert graph.run().exit_code == 0
    assert any("cannot store the VTube Studio token" in r.getMessage() for r in caplog.records)
    assert graph.nodes["vts"].sent > 10


def test_a_sender_that_dies_ends_the_run_loudly(vts, tmp_path, monkeypatch):
    from facegraph.plugins.sinks.vtubestudio import VtubeStudioSink

    def broken(self):
        raise RuntimeError("a bug in the sender")
    monkeypatch.setattr(VtubeStudioSink, "_send_loop", broken)
    result = vts_graph(live_frames(60), tmp_path, vts.port).run()
    assert result.exit_code != 0 and "the VTube Studio sender stopped: RuntimeError: a bug in the sender" in result.message
