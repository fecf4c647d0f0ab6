"""sink.maya against the fake command port: exact commands, splitting, errors, keys, restarts."""

import logging
import socket

import numpy as np
import pytest

from facegraph.engine import build_graph
from facegraph.engine.errors import GraphError
from facegraph.engine.testing import TESTING_TYPES, Pause, Running, source
from facegraph.values.weights import Weights
from facegraph.plugins.net.maya_port import pack_commands
from tests.fakes.maya_server import FakeMayaServer
from tests.support import ARKIT, finished, free_port


def w(values, names=("jawOpen", "smile")):
    return Weights(tuple(names), np.asarray(values, np.float32))


def maya_graph(items, mode="offline", fps=0.0, **config):
    spec = {"version": 1, "mode": mode, "nodes": [
        source("src", items, "Weights", fps),
        {"id": "maya", "type": "sink.maya", "inputs": {"weights": "src.out"},
         "config": {"blendshape": "blendShape1", **config}}]}
    return build_graph(spec, extra_types=TESTING_TYPES)


@pytest.fixture
def maya():
    server = FakeMayaServer({"blendShape1": ["jawOpen", "smile", *ARKIT]}).start()
    yield server
    server.stop()


def test_one_sentinel_command_per_frame_sets_every_weight_once(maya):
    result = maya_graph([w([0.5, 0.25]), w([1.0, 0.0])], port=maya.port).run()
    assert result.exit_code == 0 and result.stats.nodes["maya"].errors == 0
    assert maya.messages == [
        "(cmds.setAttr('blendShape1.jawOpen',0.5),cmds.setAttr('blendShape1.smile',0.25),'fg:ok')[-1]",
        "(cmds.setAttr('blendShape1.jawOpen',1),cmds.setAttr('blendShape1.smile',0),'fg:ok')[-1]"]
    assert maya.replies == ["fg:ok", "fg:ok"]
    # no double execution: Maya re-runs a None result with exec; the sentinel prevents it
    assert maya.cmds.calls == [("setAttr", "blendShape1.jawOpen", 0.5), ("setAttr", "blendShape1.smile", 0.25),
                               ("setAttr", "blendShape1.jawOpen", 1.0), ("setAttr", "blendShape1.smile", 0.0)]


def test_aliases_map_rig_names(maya):
    maya_graph([w([0.5, 0.75], ("jaw", "smile"))], port=maya.port, aliases={"jaw": "jawOpen"}).run()
    assert maya.cmds.attrs == {"blendShape1.jawOpen": 0.5, "blendShape1.smile": 0.75}


def test_keyframes_at_seq_plus_offset(maya):
    maya_graph([w([0.1, 0.2]), w([0.3, 0.4])], port=maya.port, keyframe=True, frame_offset=100).run()
    assert maya.cmds.keys == [("blendShape1", "jawOpen", 100.0, pytest.approx(0.1)),
                              ("blendShape1", "smile", 100.0, pytest.approx(0.2)),
                              ("blendShape1", "jawOpen", 101.0, pytest.approx(0.3)),
                              ("blendShape1", "smile", 101.0, pytest.approx(0.4))]


def test_52_shapes_split_below_buffer_size(maya):
    values = np.linspace(0, 1, 52)
    result = maya_graph([w(values, ARKIT)], port=maya.port, buffer_size=512).run()
    assert result.stats.nodes["maya"].errors == 0
    assert len(maya.messages) > 1 and all(len(m.encode()) < 512 for m in maya.messages)
    assert maya.oversized == 0
    np.testing.assert_allclose([maya.cmds.attrs[f"blendShape1.{n}"] for n in ARKIT], values, atol=1e-5)


def test_pack_commands_never_reaches_buffer_size():
    calls = [f"cmds.setAttr('bs.n{i:03d}',0.5)" for i in range(200)]
    for size in (256, 300, 1000, 4096):
        commands = pack_commands(calls, size)
        assert all(len(c) < size for c in commands)
        assert sum(c.count("cmds.") for c in commands) == 200


def test_fake_port_closes_on_oversized_command_like_the_docs_say(maya):
    with socket.create_connection(("127.0.0.1", maya.port)) as s:
        s.sendall(b"1+1" + b" " * 5000)
        s.settimeout(5)
        assert s.recv(100) == b""  # closed without a reply
    assert maya.oversized == 1


def test_maya_error_is_logged_with_its_command(maya, caplog):
    result = maya_graph([w([0.5, 0.5])] * 3, port=maya.port, blendshape="blendShape9").run()
    assert result.exit_code == 3 and result.stats.nodes["maya"].errors == 3   # ran to the end; 3: keys were lost
    logged = [r.getMessage() for r in caplog.records if "Maya error" in r.getMessage()]
    assert len(logged) == 1
    assert "No object matches name: blendShape9.jawOpen" in logged[0]
    assert "command: (cmds.setAttr('blendShape9.jawOpen',0.5)" in logged[0]


def test_bad_runtime_names_and_nan_are_refused_before_sending(maya):
    items = [w([0.5], ("bad name')",)), w([np.nan, 0.1]), w([np.inf, 0.1]), w([0.2, 0.3])]
    result = maya_graph(items, port=maya.port).run()
    assert result.stats.nodes["maya"].errors == 3
    assert len(maya.messages) == 1 and maya.cmds.attrs == {"blendShape1.jawOpen": pytest.approx(0.2),
                                                           "blendShape1.smile": pytest.approx(0.3)}


@pytest.mark.parametrize("config, field", [
    ({"blendshape": "bs1'); import os; ('"}, "blendshape"),
    ({"blendshape": "1bad"}, "blendshape"),
    ({"aliases": {"jaw": "jaw.open"}}, "aliases.jaw"),
    ({"aliases": {"jaw": "x'+__import__('os')+'"}}, "aliases.jaw"),
    ({"blendshape": "bs1\n"}, "blendshape"),            # a trailing newline would end the command line
    ({"aliases": {"jaw": "jawOpen\n"}}, "aliases.jaw"),
    ({"buffer_size": 100}, "buffer_size"),
])
def test_unsafe_names_are_validation_errors(config, field):
    with pytest.raises(GraphError, match=f"config '{field}'"):
        maya_graph([], **config)


def test_offline_waits_for_a_restarted_maya_and_loses_nothing(maya):
    values = [i / 10 for i in range(10)]
    items = [w([v, 0.0]) for v in values[:5]] + [Pause(0.5)] + [w([v, 0.0]) for v in values[5:]]
    with Running(maya_graph(items, port=maya.port, retry_max=0.1)) as run:
        run.wait_for(lambda: len(maya.messages) >= 5)
        maya.restart(down_for=1.5)  # down while frame 5 is due
        result = finished(run, 30)
    assert result.exit_code == 0 and result.stats.nodes["maya"].errors == 0
    assert maya.connections == 2
    sent = [c[2] for c in maya.cmds.calls if c[1] == "blendShape1.jawOpen"]
    assert sent == pytest.approx(values)


def test_live_drops_while_maya_is_down_then_resumes(maya, caplog):
    items = [w([i / 100, 0.0]) for i in range(60)]
    with Running(maya_graph(items, mode="live", fps=50, port=maya.port, retry_max=0.1)) as run:
        run.wait_for(lambda: len(maya.messages) >= 5)
        maya.restart(down_for=0.4)
        result = finished(run, 30)
    stats = result.stats.nodes["maya"]
    assert result.exit_code == 0
    assert stats.errors > 0  # frames dropped while down are counted
    assert maya.cmds.attrs["blendShape1.jawOpen"] == pytest.approx(0.59)  # resumed: the last frame arrived
    assert len([r for r in caplog.records if "unavailable" in r.getMessage()]) == 1  # logged once
    assert any("back after" in r.getMessage() for r in caplog.records)


def test_no_maya_in_live_mode_keeps_the_graph_alive(caplog):
    port = free_port(socket.SOCK_STREAM)
    with caplog.at_level(logging.WARNING, logger="facegraph"):
        result = maya_graph([w([0.5, 0.5])] * 5, mode="live", port=port).run()
    assert result.exit_code == 0 and result.stats.nodes["maya"].errors >= 1
    assert any("commandPort(name=" in r.getMessage() for r in caplog.records)


def test_busy_maya_reply_timeout_reconnects(maya):
    maya.reply_delay = 0.6
    result = maya_graph([w([0.5, 0.5]), w([0.6, 0.6])], mode="live", port=maya.port, reply_timeout=0.2).run()
    assert result.exit_code == 0 and result.stats.nodes["maya"].errors >= 1


def test_offline_a_maya_that_never_answers_in_time_ends_the_run_after_three_tries(maya, caplog):
    """It accepts connections but replies later than reply_timeout: no endless resend loop, one clear error."""
    maya.reply_delay = 0.6
    with caplog.at_level(logging.WARNING, logger="facegraph"):
        result = maya_graph([w([0.5, 0.5]), w([0.6, 0.6])], mode="offline", port=maya.port, reply_timeout=0.2).run()
    assert result.exit_code == 1
    assert "did not answer frame 0 within reply_timeout 0.2 s" in result.message
    assert maya.connections <= 4                                  # the first connection and at most 3 more


def test_a_peer_that_never_ends_its_reply_is_cut_off_not_buffered_forever():
    """A 'Maya' that answers with bytes but no NUL terminator: one clear error, the buffer bounded."""
    import socket
    import threading

    from facegraph.plugins.net.maya_port import MAX_REPLY, CommandPort, MayaUnavailable

    server = socket.create_server(("127.0.0.1", 0))
    sent = []

    def babble():
        conn, _ = server.accept()
        conn.recv(4096)
        try:
            while sum(sent) < 8 * MAX_REPLY:        # far more than the limit, never a NUL
                conn.sendall(b"x" * 65536)
                sent.append(65536)
        except OSError:
            pass                                     # the client gave up: what we want
        conn.close()

    thread = threading.Thread(target=babble, daemon=True)
    thread.start()
    port = CommandPort("127.0.0.1", server.getsockname()[1], reply_timeout=10)
    port.connect()
    with pytest.raises(MayaUnavailable, match="without its NUL terminator"):
        port.execute("cmds.ls()")
    assert not port.connected and port._buffer == b""
    thread.join(10)
    server.close()
