"""filter.remap (dead zone, gain, offset, curves, globs, clamp) and filter.mirror (ARKit pairs, pose)."""

import numpy as np
import pytest

from facegraph.engine import GraphError
from facegraph.plugins.filters.mirror import mirror_name, mirror_permutation
from facegraph.engine.testing import run_node, stamped

from tests.support.filters import expression, filter_graph, pose, weights

ARKIT = ["browDownLeft", "browDownRight", "browInnerUp", "browOuterUpLeft", "browOuterUpRight", "cheekPuff",
         "cheekSquintLeft", "cheekSquintRight", "eyeBlinkLeft", "eyeBlinkRight", "eyeLookDownLeft",
         "eyeLookDownRight", "eyeLookInLeft", "eyeLookInRight", "eyeLookOutLeft", "eyeLookOutRight",
         "eyeLookUpLeft", "eyeLookUpRight", "eyeSquintLeft", "eyeSquintRight", "eyeWideLeft", "eyeWideRight",
         "jawForward", "jawLeft", "jawOpen", "jawRight", "mouthClose", "mouthDimpleLeft", "mouthDimpleRight",
         "mouthFrownLeft", "mouthFrownRight", "mouthFunnel", "mouthLeft", "mouthLowerDownLeft",
         "mouthLowerDownRight", "mouthPressLeft", "mouthPressRight", "mouthPucker", "mouthRight",
         "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper", "mouthSmileLeft",
         "mouthSmileRight", "mouthStretchLeft", "mouthStretchRight", "mouthUpperUpLeft", "mouthUpperUpRight",
         "noseSneerLeft", "noseSneerRight", "tongueOut"]


def remap(config, mapping):
    run = run_node("filter.remap", config, stamped([weights(mapping)]))
    assert run.exit_code == 0, run.message
    return run.packets[0].value.as_dict()


def test_remap_pipeline_dead_zone_gain_offset_clamp():
    got = remap({"dead_zone": 0.2, "gain": 2.0, "offset": -0.1}, {"a": 0.1, "b": 0.6, "c": 1.0, "d": 0.2})
    assert got["a"] == pytest.approx(0.0 * 2 - 0.1 + 0.1)          # in the dead zone -> 0 -> -0.1 -> clamped 0
    assert got["b"] == pytest.approx(2 * (0.6 - 0.2) / 0.8 - 0.1)   # rescaled so 1 stays 1
    assert got["c"] == 1.0 and got["d"] == 0.0


def test_remap_curves():
    got = remap({"shapes": {"s": {"curve": "smoothstep"}, "g": {"curve": "gamma", "gamma": 2.0}}},
                {"s": 0.25, "g": 0.5, "l": 0.3})
    assert got["s"] == pytest.approx(0.25 * 0.25 * (3 - 0.5))
    assert got["g"] == pytest.approx(0.25)
    assert got["l"] == pytest.approx(0.3)


def test_remap_globs_apply_in_order_later_wins():
    config = {"shapes": {"mouth*": {"gain": 2.0}, "mouthSmile*": {"gain": 0.5, "offset": 0.1}}}
    got = remap(config, {"mouthSmileLeft": 0.4, "mouthFunnel": 0.4, "jawOpen": 0.4})
    assert got == pytest.approx({"mouthSmileLeft": 0.3, "mouthFunnel": 0.8, "jawOpen": 0.4})


def test_remap_unclamped_for_signed_coefficients():
    got = remap({"clamp": False, "gain": 2.0, "dead_zone": 0.1}, {"a": -0.6, "b": 0.05})
    assert got["a"] == pytest.approx(2 * -(0.6 - 0.1) / 0.9) and got["b"] == 0.0


@pytest.mark.parametrize("config, message", [
    ({"shapes": {"jaw*": {"gian": 2}}}, "unknown key; did you mean 'gain'"),
    ({"shapes": {"jaw*": 2}}, "expected a map"),
    ({"curve": "cubic"}, "expected one of linear, smoothstep, gamma"),
])
def test_remap_config_errors_name_the_field(config, message):
    with pytest.raises(GraphError, match=message):
        filter_graph("filter.remap", config, "r")


def test_mirror_swaps_every_arkit_left_right_pair():
    pairs = [(n, n[:-4] + "Right") for n in ARKIT if n.endswith("Left")]
    assert len(ARKIT) == 52 and len(pairs) == 20  # 40 sided names, 12 central ones
    for left, right in pairs:
        assert mirror_name(left) == right and mirror_name(right) == left
    values = {name: i / 100 for i, name in enumerate(ARKIT)}
    out = run_node("filter.mirror", {}, stamped([weights(values)])).packets
    got = out[0].value.as_dict()
    for left, right in pairs:
        assert got[left] == pytest.approx(values[right]) and got[right] == pytest.approx(values[left])
    for name in ("jawOpen", "browInnerUp", "cheekPuff", "tongueOut", "mouthFunnel"):
        assert got[name] == pytest.approx(values[name])
    assert list(got) == ARKIT  # names keep their order


def test_mirror_other_conventions_and_explicit_pairs():
    names = ("brow_L", "brow_R", "lid.L", "lid.R", "lip_Lower", "eyeLeft", "cheekA", "cheekB")
    perm = mirror_permutation(names, [["cheekA", "cheekB"]])
    assert [names[i] for i in perm] == ["brow_R", "brow_L", "lid.R", "lid.L", "lip_Lower", "eyeLeft",
                                        "cheekB", "cheekA"]


def test_mirror_pose_yaw_and_roll_flip():
    head = pose(yaw=20.0, pitch=10.0, roll=-5.0)
    out = run_node("filter.mirror", {}, stamped([expression({"eyeBlinkLeft": 1.0, "eyeBlinkRight": 0.0}, head)])).packets
    face = out[0].value.faces[0]
    assert face.as_dict() == {"eyeBlinkLeft": 0.0, "eyeBlinkRight": 1.0}
    assert (face.pose.yaw, face.pose.pitch, face.pose.roll) == pytest.approx((-20.0, 10.0, 5.0))
    # the matrix is the mirrored one: the same as building it from the mirrored angles
    np.testing.assert_allclose(face.pose.rotation, pose(-20.0, 10.0, 5.0).rotation, atol=1e-5)
    assert face.pose.translation[0] == pytest.approx(-0.1)
    kept = run_node("filter.mirror", {"pose": False}, stamped([expression({"a": 0.5}, head)])).packets
    assert kept[0].value.faces[0].pose.yaw == pytest.approx(20.0)
