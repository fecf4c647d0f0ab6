"""animate.peak: curve shape, frame count, the animation's own clock, real-time play and loop."""

import numpy as np
import pytest

from facegraph.engine import GraphError
from facegraph.engine import Packet
from facegraph.engine.runtime import StartError
from facegraph.plugins.filters.peak import PeakNode, curve, frame_counts
from facegraph.engine.testing import open_node, run_node, stamped

from tests.support.filters import NO_FACE, expression, filter_graph, pose, weights

PEAK = {"jawOpen": 0.8, "mouthSmileLeft": 0.4}


@pytest.mark.parametrize("easing", ["linear", "smoothstep"])
def test_curve_neutral_first_peak_exact_monotonic_rise_and_fall(easing):
    run = run_node("animate.peak", {"fps": 30, "attack": 0.5, "hold": 0.2, "release": 0.4,
                                               "easing": easing}, stamped([weights(PEAK)], [10.0]))
    assert run.exit_code == 0
    frames = np.stack([p.value.values for p in run.packets])
    assert len(frames) == round((0.5 + 0.2 + 0.4) * 30) == 33                  # duration x fps
    assert frames[0].tolist() == [0.0, 0.0]                                   # neutral first
    np.testing.assert_array_equal(frames[15], weights(PEAK).values)            # frame attack*fps = the peak
    np.testing.assert_array_equal(frames[15:21], np.repeat(frames[15:16], 6, 0))  # held 0.2 s
    rise = frames[:16, 0]
    assert np.all(np.diff(rise) > 0)                                          # strictly rising
    fall = frames[21:, 0]
    assert np.all(np.diff(fall) < 0) and fall[-1] == 0.0                       # back to neutral at the end
    assert frames.max() == pytest.approx(0.8)                                 # never overshoots
    if easing == "linear":
        np.testing.assert_allclose(rise, np.arange(16) / 15 * 0.8, rtol=1e-6)  # the paper's interpolation
    else:
        assert rise[1] < 0.8 / 15                                             # smoothstep starts slow


def test_the_animation_clock_seq_and_t():
    out = run_node("animate.peak", {"fps": 10, "attack": 0.2, "hold": 0.0, "release": 0.2}, stamped([weights(PEAK), weights(PEAK)], [3.0, 3.05])).packets
    assert [p.seq for p in out] == list(range(8))                             # two takes, one clock
    np.testing.assert_allclose([p.t for p in out], 3.0 + np.arange(8) / 10)


def test_frame_counts_add_up_and_loop_curve_is_periodic():
    for attack, hold, release, fps in [(0.25, 0.1, 0.33, 30), (1.0, 0.0, 1.0, 24), (0.0, 0.5, 0.5, 60)]:
        a, h, r = frame_counts(attack, hold, release, fps)
        assert a + h + r == round((attack + hold + release) * fps)
    assert curve(0.1, 0.0, 0.1, 10, "linear", loop=False).tolist() == [0.0, 1.0]   # the peak frame wins
    assert curve(0.1, 0.1, 0.1, 10, "linear", loop=False).tolist() == [0.0, 1.0, 0.0]
    looped = curve(0.1, 0.0, 0.1, 30, "linear", loop=True)
    assert looped[0] == 0.0 and looped[-1] > 0.0                              # the next cycle supplies neutral
    np.testing.assert_allclose(np.diff(looped[3:]), -1 / 3)                   # even steps across the seam


def test_expression_peak_keeps_pose_and_no_face_is_a_counted_error():
    head = pose(yaw=15.0)
    run = run_node("animate.peak", {"fps": 10, "attack": 0.1, "hold": 0.0, "release": 0.2}, stamped([NO_FACE, expression(PEAK, head)]))
    assert run.stats.nodes["node"].errors == 1
    assert len(run.packets) == 3 and run.packets[2].value.faces[0].values.tolist() == [0.0, 0.0]
    assert run.packets[0].value.faces[0].as_dict() == {"jawOpen": 0.0, "mouthSmileLeft": 0.0}
    assert run.packets[1].value.faces[0].values[0] == pytest.approx(0.8)
    assert run.packets[1].value.faces[0].pose.yaw == pytest.approx(15.0)


def test_config_errors():
    with pytest.raises(GraphError, match="at least one frame"):
        filter_graph("animate.peak", {"hold": 0, "release": 0}, "p", "offline")
    with pytest.raises(StartError, match="node 'p' \\(animate.peak\\): config 'loop': .* needs real time"):
        filter_graph("animate.peak", {"loop": True}, "p", "offline").run()


def realtime_peak(config):
    now = [100.0]
    node, emitted = open_node(PeakNode, {"fps": 100, "attack": 0.03, "hold": 0.0, "release": 0.03,
                                            "realtime": True, **config}, clock=lambda: now[0])
    return node, emitted, now


def play(node, now, until):
    """Fire the node's timers as the runtime would, up to clock time `until`, one due timer at a time."""
    timers = node.ctx.timers
    while (due := timers.next_due()) is not None and due <= until:
        now[0] = due
        timers.run_due(due)


def test_realtime_plays_the_envelope_one_timer_per_frame_then_goes_idle():
    node, emitted, now = realtime_peak({})
    node.process({"in": Packet(weights(PEAK), 0, 0.0, "s")})
    assert emitted == []                                  # nothing at once: each frame is a timer
    play(node, now, 101.0)
    amounts = [p.value.values[0] / np.float32(0.8) for p in emitted]
    assert amounts == pytest.approx([0.0, 1 / 3, 2 / 3, 1.0, 0.5, 0.0])   # neutral -> peak -> neutral
    assert [p.seq for p in emitted] == list(range(6))
    np.testing.assert_allclose([p.t for p in emitted], 100.0 + np.arange(6) / 100)   # played on time
    assert node.ctx.timers.next_due() is None             # idle: nothing keeps the node open
    node.close()                                          # returns at once


def test_realtime_loop_repeats_and_a_newer_peak_takes_over_at_the_next_cycle():
    node, emitted, now = realtime_peak({"loop": True})
    node.process({"in": Packet(weights(PEAK), 0, 0.0, "s")})
    play(node, now, 100.025)                             # three frames of the first cycle
    node.process({"in": Packet(weights({"jawOpen": 0.4, "mouthSmileLeft": 0.0}), 1, 0.0, "s")})
    play(node, now, 100.115)
    jaw = [float(p.value.values[0]) for p in emitted]
    assert len(jaw) == 12 and jaw[:6] == pytest.approx([0.0, 0.8 / 3, 1.6 / 3, 0.8, 0.8 * 2 / 3, 0.8 / 3])
    assert jaw[6:] == pytest.approx([0.0, 0.4 / 3, 0.8 / 3, 0.4, 0.4 * 2 / 3, 0.4 / 3])   # the new peak
    assert node.ctx.timers.next_due() is not None        # looping: plays on until the graph stops
    node.close()


def test_realtime_take_of_a_still_plays_to_its_end_after_the_source_ended():
    run = run_node("animate.peak", {"fps": 100, "attack": 0.03, "hold": 0.0, "release": 0.03, "realtime": True},
                   [weights(PEAK)])
    assert run.exit_code == 0                            # the image ended first; the node waited for its take
    assert [p.seq for p in run.packets] == list(range(6)) and run.values[-1].values.tolist() == [0.0, 0.0]
