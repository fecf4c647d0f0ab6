"""filter.hold: hold / ease / return timings in packet time, no-face packets, and silence (watchdog)."""

import numpy as np
import pytest

from facegraph.engine import Packet, build_graph
from facegraph.engine.runtime import Runtime
from facegraph.engine.testing import TESTING_TYPES, Pause, open_node, run_node, source, stamped
from facegraph.plugins.filters.hold import HoldFilter, HoldState, is_held

from tests.support.filters import NO_FACE, expression, pose, weights


def a(value):
    return float(value.values[0])


def test_hold_ease_return_timeline_linear():
    state = HoldState(hold=0.5, ease_time=0.5, return_time=0.25, curve="linear")
    assert state.no_face(0.0) is None                        # nothing seen yet: nothing to hold
    assert a(state.face(weights({"a": 1.0}), 0.0)) == 1.0
    timeline = {0.3: 1.0, 0.5: 1.0, 0.75: 0.5, 0.9: 0.2, 1.0: 0.0, 3.0: 0.0}
    for t, expected in timeline.items():
        assert a(state.no_face(t)) == pytest.approx(expected), t
    # the face returns at t = 3.0 showing 0.8: blend from what was shown (0) over 0.25 s
    returns = {3.0: 0.0, 3.125: 0.4, 3.25: 0.8, 3.5: 0.8}
    for t, expected in returns.items():
        assert a(state.face(weights({"a": 0.8}), t)) == pytest.approx(expected), t


def test_hold_smoothstep_and_loss_during_return_holds_what_was_shown():
    state = HoldState(hold=0.0, ease_time=1.0, return_time=1.0, curve="smoothstep")
    state.face(weights({"a": 1.0}), 0.0)
    assert a(state.no_face(0.2)) == pytest.approx(1 - (0.04 * (3 - 0.4))) # 1 - smoothstep(0.2)
    state.no_face(2.0)                                        # fully eased: 0
    assert a(state.face(weights({"a": 1.0}), 2.5)) == 0.0     # return starts at 0
    shown = a(state.face(weights({"a": 1.0}), 3.0))
    assert shown == pytest.approx(0.5)
    # lost again mid-return: the hold starts from the blended value, timed from the last good packet
    assert a(state.no_face(3.0)) == pytest.approx(0.5)
    assert a(state.no_face(3.5)) == pytest.approx(0.5 * 0.5)


def test_hold_node_on_no_face_weights_and_expression():
    config = {"hold_ms": 100, "ease_ms": 100, "return_ms": 0, "curve": "linear"}
    values = [weights({"a": 0.6}), weights({"a": 0.0}, face=False), weights({"a": 0.0}, face=False),
              weights({"a": 0.0}, face=False), weights({"a": 0.3})]
    run = run_node("filter.hold", config, stamped(values, [0.0, 0.1, 0.15, 0.3, 0.31]))
    got = [round(a(p.value), 4) for p in run.packets]
    assert got == [0.6, 0.6, 0.3, 0.0, 0.3]
    assert [p.t for p in run.packets] == [0.0, 0.1, 0.15, 0.3, 0.31]   # answers carry the no-face packets' stamps
    assert all(p.value.face for p in run.packets) and [is_held(p.value) for p in run.packets] == [False, True, True, True, False]
    assert run.stats.nodes["node"].errors == 0

    head = pose(yaw=20.0, roll=10.0)
    values = [expression({"jawOpen": 1.0}, head), NO_FACE, NO_FACE]
    out = run_node("filter.hold", config, stamped(values, [0.0, 0.15, 0.5])).packets
    eased = out[1].value.faces[0]
    assert eased.values[0] == pytest.approx(0.5) and eased.pose.yaw == pytest.approx(10.0)
    assert eased.pose.roll == pytest.approx(5.0)
    final = out[2].value.faces[0]
    assert final.values[0] == 0.0 and final.pose.yaw == pytest.approx(0.0)
    np.testing.assert_allclose(final.pose.rotation, np.eye(3), atol=1e-6)   # facing the camera
    np.testing.assert_allclose(final.pose.translation, head.translation)     # but where it was


def test_no_face_before_any_face_passes_through():
    out = run_node("filter.hold", {}, stamped([NO_FACE, weights({"a": 0.0}, face=False)])).packets
    assert out[0].value is NO_FACE or out[0].value.faces == ()
    assert out[1].value.face is False


def hold_node(config, clock, mode="offline"):
    node, emitted = open_node(HoldFilter, config, mode, clock)
    node.clock = clock
    return node, emitted


def test_silence_is_detected_on_the_arrival_clock_and_stamped_on_the_stream_clock():
    now = [100.0]
    node, _ = hold_node({"hold_ms": 100, "ease_ms": 200, "curve": "linear", "silence_ms": 50}, lambda: now[0])
    node.process({"in": Packet(weights({"a": 1.0}), 7, 5.0, "src")})   # stream clock 5.0, arrives at 100.0
    assert node.check_silence(100.04) is None                          # not silent long enough
    seq, t, value = node.check_silence(100.06)
    assert (seq, t, a(value)) == (8, pytest.approx(5.06), 1.0)         # holding
    seq, t, value = node.check_silence(100.2)
    assert (seq, t, a(value)) == (9, pytest.approx(5.2), pytest.approx(0.5))
    seq, t, value = node.check_silence(100.4)
    assert (seq, a(value)) == (10, 0.0)
    assert node.check_silence(100.5) is None                           # neutral shown once: quiet now
    now[0] = 101.0
    back = node.process({"in": Packet(weights({"a": 0.9}), 8, 6.0, "src")})
    assert a(back) == 0.0                                              # blending in from neutral (return_ms)
    assert node.check_silence(101.01) is None
    node.close()


def test_the_watchdog_timer_re_emits_after_the_silence_timeout_and_goes_quiet_at_neutral():
    now = [0.0]
    node, emitted = hold_node({"hold_ms": 125, "ease_ms": 125, "curve": "linear", "silence_ms": 125,
                               "silence_fps": 16}, lambda: now[0], mode="live")
    timers = node.ctx.timers
    node.process({"in": Packet(weights({"a": 1.0}), 3, 50.0, "src")})
    for tick in range(1, 7):                       # the runtime fires the timer every 1/16 s
        now[0] = tick / 16
        timers.run_due(now[0])
    assert [(p.seq, p.t, a(p.value)) for p in emitted] == [
        (4, 50.125, 1.0), (5, 50.1875, 0.5), (6, 50.25, 0.0)]   # silent from 125 ms, then neutral once
    assert all(is_held(p.value) for p in emitted)
    node.process({"in": Packet(weights({"a": 1.0}), 4, 51.0, "src")})  # the face is back at 0.375 s
    now[0] = 0.4375
    timers.run_due(now[0])
    assert len(emitted) == 3                                            # not silent again yet
    now[0] = 0.5
    timers.run_due(now[0])
    assert [(p.seq, p.t) for p in emitted[3:]] == [(5, 51.125)]         # the watchdog is still on


def test_watchdog_emits_while_the_input_is_silent_in_a_live_graph():
    run = run_node("filter.hold", {"hold_ms": 0, "ease_ms": 200, "return_ms": 0, "silence_ms": 100,
                                   "silence_fps": 50}, [weights({"a": 1.0}), Pause(1.0), weights({"a": 1.0})],
                   mode="live")
    assert run.exit_code == 0
    synthetic = [p for p in run.packets if is_held(p.value)]
    assert len(synthetic) >= 2
    values = [a(p.value) for p in synthetic]
    assert values == sorted(values, reverse=True) and values[-1] == 0.0    # eased down to neutral
    ts = [p.t for p in run.packets]
    assert ts == sorted(ts)
    assert a(run.packets[-1].value) == 1.0 and not is_held(run.packets[-1].value)  # the face came back
    assert run.stats.nodes["node"].packets_out == len(run.packets)


def test_offline_graphs_never_invent_frames():
    node, _ = open_node(HoldFilter, {}, "offline")
    assert node.watchdog is None and not node.ctx.timers


def test_the_watchdog_fires_when_hold_runs_chained_on_the_node_before_it():
    # As in the webcam graphs: hold is chained onto an upstream node's thread, whose loop runs hold's timers.
    spec = {"version": 1, "mode": "live", "nodes": [
        source("src", [weights({"a": 1.0}), Pause(1.0), weights({"a": 1.0})], "Weights"),
        {"id": "head", "type": "util.delay", "config": {"ms": 0.01}, "inputs": {"in": "src.out"}},
        {"id": "node", "type": "filter.hold", "inputs": {"in": "head.out"},
         "config": {"hold_ms": 0, "ease_ms": 200, "return_ms": 0, "silence_ms": 100, "silence_fps": 50}},
        {"id": "sink", "type": "testing.collect", "inputs": {"in": "node.out"}}]}
    graph = build_graph(spec, extra_types=TESTING_TYPES)
    runtime = Runtime(graph)
    assert runtime.runners["node"].head is runtime.runners["head"]
    assert runtime.run().exit_code == 0
    synthetic = [p for p in graph.nodes["sink"].received if is_held(p.value)]
    assert len(synthetic) >= 2 and a(synthetic[-1].value) == 0.0     # eased down to neutral while silent
