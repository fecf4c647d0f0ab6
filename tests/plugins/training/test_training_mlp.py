"""The numpy rig-mapper trainer: exact gradients, learning, and an ONNX export that matches it."""

import json

import numpy as np
import onnxruntime as ort
import pytest

from facegraph.plugins.training.export import save_mlp
from facegraph.plugins.training.mlp_fit import MLP, MLPConfig, _gradients, train
from facegraph.plugins.rigs.rig import ExclusionRule
from facegraph.plugins.training.sampling import sample_weights


@pytest.mark.parametrize("activation", ["relu", "leaky_relu"])
@pytest.mark.parametrize("clamp", [True, False])
def test_gradients_match_finite_differences(activation, clamp):
    rng = np.random.default_rng(3)
    model = MLP.initialise(4, 3, MLPConfig(hidden=5, activation=activation, clamp=clamp, seed=2))
    model.w1, model.b1, model.w2, model.b2 = (p.astype(np.float64) for p in model.params())
    x = rng.normal(size=(6, 4))
    y = rng.uniform(0, 1, size=(6, 3))
    _, grads = _gradients(model, x, y)
    eps = 1e-6
    for param, grad in zip(model.params(), grads):
        flat, gflat = param.reshape(-1), grad.reshape(-1)
        for i in range(0, flat.size, max(1, flat.size // 7)):
            keep = flat[i]
            flat[i] = keep + eps
            up = _gradients(model, x, y)[0]
            flat[i] = keep - eps
            down = _gradients(model, x, y)[0]
            flat[i] = keep
            assert gflat[i] == pytest.approx((up - down) / (2 * eps), rel=1e-4, abs=1e-7)


def test_training_learns_a_smooth_map():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(3000, 8)).astype(np.float32)
    target = 1 / (1 + np.exp(-(x @ rng.normal(size=(8, 5)))))
    result = train(x[:2500], target[:2500], x[2500:], target[2500:], MLPConfig(hidden=64, epochs=60, seed=1))
    baseline = float(np.mean(np.abs(target[2500:] - target[:2500].mean(0))))
    assert result.val_mae < 0.25 * baseline
    assert result.history[-1][0] == result.epochs_run and result.best_epoch <= result.epochs_run


def test_onnx_export_computes_the_same_function(tmp_path):
    model = MLP.initialise(6, 4, MLPConfig(hidden=16, seed=5))
    path = save_mlp(model, tmp_path / "m.onnx", [f"c{i}" for i in range(6)], ["a", "b", "c", "d"],
                    {"regressor": "test.set", "rig": "toy"})
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    x = np.random.default_rng(2).normal(size=(10, 6)).astype(np.float32) * 4
    out = session.run(None, {"coefficients": x})[0]
    np.testing.assert_allclose(out, model.predict(x), atol=1e-5)
    assert out.min() >= 0 and out.max() <= 1
    meta = session.get_modelmeta().custom_metadata_map
    assert json.loads(meta["output_names"]) == ["a", "b", "c", "d"] and meta["regressor"] == "test.set"


def test_sampling_respects_exclusion_rules_and_reports_rejections():
    names = [f"s{i}" for i in range(12)]
    rules = [ExclusionRule(("s0", "s1")), ExclusionRule(("s2", "s3", "s4"))]
    samples = sample_weights(names, rules, 2000, seed=1)
    w = samples.weights
    assert w.shape == (2000, 12) and w.min() >= 0 and w.max() <= 1
    assert not np.any((w[:, 0] > 0.05) & (w[:, 1] > 0.05))
    assert not np.any(((w[:, 2:5] > 0.05).sum(1)) > 1)
    assert 0 < samples.rejection_rate < 0.6
    active = (w > 0).sum(1)
    assert active.max() <= 6 and np.mean(active == 0) < 0.1


def test_sampling_rejects_rules_naming_unknown_shapes():
    with pytest.raises(ValueError, match="jawOpn"):
        sample_weights(["jawOpen"], [ExclusionRule(("jawOpn", "jawOpen"))], 10)


def test_straight_through_clamp_gradient_revives_an_output_stuck_below_zero():
    from facegraph.plugins.training.mlp_fit import _gradients

    model = MLP.initialise(2, 1, MLPConfig(hidden=3, seed=0))
    model.b2[:] = -5.0                                   # raw output far below 0: clamped to 0
    x = np.ones((4, 2), np.float32)
    target = np.full((4, 1), 0.7, np.float32)            # but the shape is active
    _, exact = _gradients(model, x, target)
    _, through = _gradients(model, x, target, through=True)
    assert not np.any(exact[3]) and through[3][0] < 0    # exact: no gradient; through: raise the output
    zero = np.zeros((4, 1), np.float32)
    _, idle = _gradients(model, x, zero, through=True)
    assert not np.any(idle[3])                           # a target of 0 below 0 is already right
