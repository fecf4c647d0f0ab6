"""The shipped I/O graphs run: sine_to_vmc, sine_to_csv, the zmq_send/zmq_receive pair, sine_to_maya."""

import json

from facegraph.engine import load_graph
from facegraph.engine.testing import Running
from tests.fakes.livelink_csv import LLF_HEADER, read_like_epic
from tests.fakes.maya_server import FakeMayaServer
from tests.fakes.osc_receiver import OscReceiver
from tests.support import ARKIT, REPO, finished
from tests.support.zmq import tcp_endpoint

GRAPHS = REPO / "graphs"


def test_sine_to_vmc_reaches_an_osc_receiver():
    receiver = OscReceiver()
    try:
        result = load_graph(GRAPHS / "sine_to_vmc.yaml", ["sine.count=3", "sine.fps=0", f"osc.port={receiver.port}"],
                            mode="offline").run()
        assert result.exit_code == 0
        got = receiver.wait(3 * 55)
    finally:
        receiver.close()
    # status first (a sine source has a "face" but no pose: tracking 1, no bones), Apply last
    assert [a for a, _ in got[:55]] == (["/VMC/Ext/OK", "/VMC/Ext/T"] + ["/VMC/Ext/Blend/Val"] * 52
                                        + ["/VMC/Ext/Blend/Apply"])
    assert got[0][1] == (1, 3, 0, 1)
    assert [args[0] for _, args in got[2:54]] == ARKIT


def test_sine_to_csv_writes_a_live_link_face_take(tmp_path):
    take = tmp_path / "take.csv"
    assert load_graph(GRAPHS / "sine_to_csv.yaml", [f"take.path={take}", "sine.count=30"]).run().exit_code == 0
    header, rows, seconds = read_like_epic(take)
    assert ",".join(header) == LLF_HEADER and len(rows) == 30
    assert rows[0][0] == "00:00:00:00.000" and seconds == sorted(seconds) and seconds[-1] > seconds[0]


def test_zmq_send_and_receive_pair(tmp_path):
    endpoint = tcp_endpoint()
    out = tmp_path / "rx.jsonl"
    # offline + no conflate: nothing may be dropped, so the exact stream can be checked
    with Running(GRAPHS / "zmq_receive.yaml", overrides=[f"sub.endpoint={endpoint}", f"out.path={out}",
                                                          "sub.conflate=false"], mode="offline") as receiver:
        sender = load_graph(GRAPHS / "zmq_send.yaml", [f"pub.endpoint={endpoint}", "pub.wait_subscribers=1",
                                                        "sine.count=20", "sine.fps=200"], mode="offline")
        assert sender.run().exit_code == 0
        assert finished(receiver, 20).exit_code == 0  # stopped by the sender's end message
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["seq"] for r in rows] == list(range(20))
    assert set(rows[0]["value"]) == {"jawOpen", "mouthSmileLeft", "mouthSmileRight", "eyeBlinkLeft", "eyeBlinkRight"}


def test_sine_to_maya_sets_the_aliased_weights():
    with FakeMayaServer({"blendShape1": ["jawOpen", "mouthSmileLeft", "mouthSmileRight"]}) as maya:
        result = load_graph(GRAPHS / "sine_to_maya.yaml", ["sine.count=5", "sine.fps=0", f"maya.port={maya.port}"],
                            mode="offline").run()
        assert result.exit_code == 0 and result.stats.nodes["maya"].errors == 0
        assert len(maya.messages) == 5
        assert set(maya.cmds.attrs) == {"blendShape1.jawOpen", "blendShape1.mouthSmileLeft",
                                        "blendShape1.mouthSmileRight"}
