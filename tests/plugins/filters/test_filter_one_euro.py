"""filter.one_euro and filter.ema: noise reduction with bounded lag, packet time, pose, resets."""

import math

import numpy as np
import pytest

from facegraph.engine import GraphError, Packet, build_graph
from facegraph.values.face import Expression, FaceExpression
from facegraph.engine.testing import TESTING_TYPES, open_node, run_graph, run_node, source, stamped
from facegraph.plugins.filters.channels import MAX_TRACKS
from facegraph.plugins.filters.one_euro import OneEuroFilter
from facegraph.plugins.filters.measure import error, lag_frames, moving_average
from facegraph.plugins.filters.smoothing import Ema, OneEuro

from tests.support.filters import expression, filter_graph, pose, weights


def noisy_sine(freq: float, count: int = 900, noise: float = 0.05):
    packets = run_graph([{"id": "s", "type": "source.sine", "config": {
        "names": ["a", "b", "c"], "fps": 0, "count": count, "freq": freq, "noise": noise, "seed": 3}}],
        "s.weights").packets
    n = np.arange(count)[:, None]
    clean = 0.5 + 0.5 * np.sin(2 * math.pi * freq * n / 30 + np.arange(3) * math.pi / 4)
    return [p.value for p in packets], clean


def filtered(type_name, config, values):
    run = run_node(type_name, config, stamped(values), input_type="Weights")
    assert run.exit_code == 0
    return np.stack([p.value.values for p in run.packets]).astype(np.float64)


def test_one_euro_defaults_reduce_jitter_with_bounded_lag():
    moving, clean_m = noisy_sine(0.5)
    still, clean_s = noisy_sine(0.0)
    raw_m, raw_s = (np.stack([w.values for w in v]).astype(np.float64) for v in (moving, still))
    out_m = filtered("filter.one_euro", {}, moving)
    out_s = filtered("filter.one_euro", {}, still)
    assert error(out_s, clean_s, 60) < 0.6 * error(raw_s, clean_s, 60)       # still: jitter roughly halved
    assert error(out_m, clean_m, 60) < error(raw_m, clean_m, 60)             # moving: lag costs less than it saves
    lag = lag_frames(out_m, clean_m, skip=60)
    assert 0.0 < lag < 1.0                                                   # under one frame (33 ms) at 30 fps
    # at the same lag a moving average is noisier when the face is still
    window_2 = moving_average(raw_s, 2)
    assert error(out_s, clean_s, 60) < error(window_2, clean_s, 60)


def test_one_euro_uses_packet_time_not_arrival():
    values = [weights({"a": 0.0})] + [weights({"a": 1.0})] * 5
    slow = filtered("filter.one_euro", {"beta": 0.0}, values)             # stamps 1/30 s apart
    out = run_node("filter.one_euro", {"beta": 0.0}, stamped(values, [i * 1.0 for i in range(6)])).packets
    fast = np.stack([p.value.values for p in out])
    # same packets, same arrival pattern; only the stamps differ: 1 s steps let the output settle
    assert fast[1, 0] > 0.85 and slow[1, 0] < 0.25
    alpha = 1 / (1 + 1 / (2 * math.pi * 1.0 / 30))
    assert slow[1, 0] == pytest.approx(alpha, rel=1e-5)                   # the textbook first step


def test_one_euro_repeated_or_backward_time_keeps_output_and_names_reset():
    f = OneEuro(1.0, 0.0, 1.0)
    f(np.array([0.0]), 0.0)
    first = f(np.array([1.0]), 0.1).copy()
    assert np.array_equal(f(np.array([5.0]), 0.1), first)
    assert np.array_equal(f(np.array([5.0]), 0.05), first)
    values = [weights({"a": 0.0}), weights({"a": 1.0}), weights({"b": 1.0, "c": 0.5})]
    out = run_node("filter.one_euro", {"beta": 0.0}, stamped(values)).packets
    assert out[2].value.values.tolist() == [1.0, 0.5]                                     # a new name set starts fresh


def test_one_euro_pose_only_when_configured():
    values = [expression({"jawOpen": 0.0}, pose(0.0)), expression({"jawOpen": 1.0}, pose(30.0))]
    plain = run_node("filter.one_euro", {"beta": 0.0}, stamped(values)).packets
    assert plain[1].value.faces[0].pose.yaw == pytest.approx(30.0)
    smooth = run_node("filter.one_euro", {"beta": 0.0, "pose": True, "pose_beta": 0.0}, stamped(values)).packets
    head = smooth[1].value.faces[0].pose
    assert 0.0 < head.yaw < 10.0
    assert smooth[1].value.faces[0].values[0] < 0.25
    # the rotation follows the filtered angles' rotation vector: still a rotation matrix
    r = head.rotation.astype(np.float64)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-5)


def test_ema_alpha_tau_and_config():
    values = [weights({"a": 0.0}), weights({"a": 1.0}), weights({"a": 1.0})]
    out = filtered("filter.ema", {"alpha": 0.25}, values)[:, 0]
    np.testing.assert_allclose(out, [0.0, 0.25, 0.4375], rtol=1e-6)
    default = filtered("filter.ema", {}, values)[:, 0]
    np.testing.assert_allclose(default, [0.0, 0.5, 0.75], rtol=1e-6)
    out = run_node("filter.ema", {"tau": 0.1}, stamped(values, [0.0, 0.1, 0.3])).packets
    got = [p.value.values[0] for p in out]
    expected_1 = 1 - math.exp(-1)
    np.testing.assert_allclose(got, [0.0, expected_1, expected_1 + (1 - expected_1) * (1 - math.exp(-2))],
                               rtol=1e-5)
    e = Ema(tau=0.1)
    e(np.array([0.0]), 1.0)
    assert e(np.array([1.0]), 1.0)[0] == 0.0  # no time passed: no movement
    with pytest.raises(GraphError, match="either alpha or tau"):
        filter_graph("filter.ema", {"alpha": 0.5, "tau": 0.1})


def test_filters_refuse_other_port_types_before_running():
    with pytest.raises(GraphError, match=r"expected Weights\|Expression, found Frame"):
        build_graph({"version": 1, "nodes": [
            source("s", [], "Frame"),
            {"id": "f", "type": "filter.one_euro", "inputs": {"in": "s.out"}},
            {"id": "o", "type": "sink.null", "inputs": {"in": "f.out"}}]}, extra_types=TESTING_TYPES)
    # and at run time, when an untyped upstream sends something else: a counted error
    run = run_node("filter.one_euro", {}, stamped(["not weights", weights({"a": 0.5})]))
    assert run.stats.nodes["node"].errors == 1 and len(run.packets) == 1


def test_output_type_follows_the_input_type():
    graph = build_graph({"version": 1, "nodes": [
        {"id": "s", "type": "source.sine", "config": {"count": 1}},
        {"id": "f", "type": "filter.one_euro", "inputs": {"in": "s.weights"}},
        {"id": "g", "type": "filter.ema", "inputs": {"in": "f.out"}},
        {"id": "o", "type": "sink.null", "inputs": {"in": "g.out"}}]})
    assert str(graph.port_types[("g", "out")]) == "Weights"


def test_packets_keep_their_stamps():
    out = run_node("filter.one_euro", {}, stamped([weights({"a": 0.1})] * 3, [5.0, 5.5, 6.0])).packets
    assert [(p.seq, p.t) for p in out] == [(0, 5.0), (1, 5.5), (2, 6.0)]
    assert isinstance(out[0], Packet)


def test_faces_are_filtered_separately_even_when_they_share_a_track_id():
    def frame(a, b, ids=(0, 0)):
        return Expression((FaceExpression(("x",), [a], None, ids[0]), FaceExpression(("x",), [b], None, ids[1])))

    out = run_node("filter.one_euro", {"beta": 0.0}, stamped([frame(0.0, 1.0), frame(0.0, 1.0)])).packets
    assert [f.values[0] for f in out[1].value.faces] == [0.0, 1.0]   # no cross-talk between the two faces


def test_states_of_long_gone_track_ids_are_dropped():
    values = [expression({"x": 0.5}, track_id=i) for i in range(MAX_TRACKS + 10)] + [expression({"x": 0.5})]
    node, _ = open_node(OneEuroFilter)
    for i, v in enumerate(values):
        node.process({"in": Packet(v, i, i / 30, "s")})
    assert len(node.filters) == MAX_TRACKS and len(node.sanitizer.good) == MAX_TRACKS
    assert 0 in node.filters                                          # the face seen last is kept


@pytest.mark.parametrize("kind", ["filter.one_euro", "filter.ema"])
def test_a_nan_or_glitched_time_is_counted_and_never_poisons_the_output(kind):
    config = {"beta": 0.0} if kind == "filter.one_euro" else {"tau": 0.1}
    values = [weights({"a": v}) for v in (0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.0)]
    #        fine  NaN time   fine  1e12 glitch  back to normal  backwards a little  fine
    times = [0.0, math.nan, 0.1, 1e12, 0.2, 0.15, 0.3]
    run = run_node(kind, config, stamped(values, times))
    assert run.exit_code == 0
    assert [p.seq for p in run.packets] == [0, 2, 3, 4, 6]                 # the NaN and the slightly-back packets dropped
    assert all(np.isfinite(p.value.values).all() for p in run.packets)
    assert run.stats.nodes["node"].errors == 3                   # NaN, the jump back from 1e12, 0.15 < 0.2
    assert run.packets[-1].value.values[0] > 0.6                            # still following the input, not frozen


def test_a_long_pause_restarts_the_smoothing():
    values = [weights({"a": 0.0}), weights({"a": 0.0}), weights({"a": 1.0})]
    run = run_node("filter.one_euro", {"beta": 0.0, "min_cutoff": 0.01}, stamped(values, [0.0, 0.033, 10.0]))
    assert run.packets[-1].value.values[0] == 1.0 and run.stats.nodes["node"].errors == 0
