"""NaN/inf in a packet: replaced by the last good value of that channel, counted, never passed on."""

import math

import numpy as np
import pytest

from facegraph.values.face import Expression, FaceExpression, Pose
from facegraph.plugins.filters.channels import Sanitizer
from facegraph.engine.testing import run_node, stamped

from tests.support.filters import expression, pose, weights

NODES = {
    "filter.one_euro": {}, "filter.ema": {}, "filter.remap": {}, "filter.mirror": {}, "filter.hold": {},
    "filter.calibrate": {"frames": 1}, "animate.peak": {"fps": 10, "attack": 0.1, "hold": 0.0, "release": 0.1},
}


@pytest.mark.parametrize("type_name", sorted(NODES))
def test_non_finite_values_never_reach_the_sink(type_name, tmp_path):
    config = dict(NODES[type_name])
    if type_name == "filter.calibrate":
        config["dir"] = str(tmp_path)
    values = [weights({"a": 0.4, "b": 0.2}), weights({"a": math.nan, "b": 0.3}),
              weights({"a": math.inf, "b": -math.inf}), weights({"a": 0.5, "b": 0.1})]
    run = run_node(type_name, config, stamped(values), input_type="Weights")
    assert run.exit_code == 0
    assert run.packets, "the node emitted nothing"
    assert all(np.isfinite(p.value.values).all() for p in run.packets)
    assert run.stats.nodes["node"].errors == 2          # one per bad packet, none lost for it
    assert run.stats.nodes["node"].packets_in == 4


def test_repair_uses_the_last_good_value_per_channel_and_zero_before_any():
    out = run_node("filter.remap", {}, stamped([weights({"a": math.nan, "b": 0.3}), weights({"a": 0.4, "b": 0.2}),
                                             weights({"a": math.nan, "b": math.inf})])).packets
    assert [p.value.as_dict() for p in out] == [pytest.approx({"a": 0.0, "b": 0.3}),
                                                pytest.approx({"a": 0.4, "b": 0.2}),
                                                pytest.approx({"a": 0.4, "b": 0.2})]


def test_expression_values_and_pose_are_repaired_per_track():
    s = Sanitizer()
    good = expression({"jawOpen": 0.5}, pose(yaw=10.0), track_id=3)
    s.clean(good)
    bad_pose = Pose(np.eye(3), [0.0, 0.0, math.nan], 0.0, 0.0, 0.0)
    bad = Expression((FaceExpression(("jawOpen",), [math.nan], bad_pose, 3),
                      FaceExpression(("jawOpen",), [math.inf], None, 4)), "test")
    fixed, count = s.clean(bad)
    assert count == 3
    first, second = fixed.faces
    assert first.values[0] == pytest.approx(0.5) and first.pose.yaw == pytest.approx(10.0)
    assert second.values[0] == 0.0 and second.pose is None          # track 4 never had a good value


def test_no_face_weights_do_not_become_the_last_good_value():
    out = run_node("filter.remap", {}, stamped([weights({"a": 0.4}), weights({"a": 0.9}, face=False),
                                             weights({"a": math.nan})])).packets
    assert out[2].value.values[0] == pytest.approx(0.4)
