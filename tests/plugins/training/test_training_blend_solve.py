"""The blendshape solve of stage 2: what it recovers, and that its ONNX export computes the same."""

import numpy as np
import onnx
import pytest

from facegraph.plugins.mappers.mapper_files import load_onnx_mapper
from facegraph.plugins.training.blend_solve import BlendSolve
from facegraph.plugins.training.export import save_mapper
from facegraph.plugins.training.mlp_fit import MLP, MLPConfig


def linear_rig_data(n, shapes=8, inputs=60, noise=0.01, seed=0):
    """Readings that are a linear function of sparse weights, plus noise that is large in a few
    directions no shape moves (as light and pose move the tracker's landmarks)."""
    rng = np.random.default_rng(seed)
    deltas = rng.normal(0, 1, (shapes, inputs))
    weights = rng.uniform(0, 1, (n, shapes)) * (rng.uniform(0, 1, (n, shapes)) < 0.3)
    nuisance = rng.normal(0, 1, (3, inputs))
    nuisance -= nuisance @ np.linalg.pinv(deltas) @ deltas     # orthogonal to every shape's delta
    x = 2.0 + weights @ deltas + rng.normal(0, noise, (n, inputs)) + rng.normal(0, 3, (n, 3)) @ nuisance
    return x.astype(np.float32), weights.astype(np.float32)


def test_solve_recovers_weights_through_noise_an_unweighted_fit_cannot_ignore():
    x, w = linear_rig_data(3000)
    solve = BlendSolve.fit(x[:2000], w[:2000], sparsity=0.0)
    err = np.abs(solve.solve(x[2000:]) - w[2000:])
    assert err.mean() < 0.01
    # ordinary least squares on the same data, for scale: the nuisance directions swamp it
    design = np.hstack([np.ones((2000, 1)), w[:2000]])
    coef, *_ = np.linalg.lstsq(design, x[:2000], rcond=None)
    ols = np.clip((x[2000:] - coef[0]) @ np.linalg.pinv(coef[1:]), 0, 1)
    assert np.abs(ols - w[2000:]).mean() > 5 * err.mean()


def test_solve_stays_in_the_weight_range_and_sparsity_pulls_toward_zero():
    x, w = linear_rig_data(2000, noise=0.2)
    loose = BlendSolve.fit(x, w, sparsity=0.0).solve(x)
    tight = BlendSolve.fit(x, w, sparsity=5.0).solve(x)
    assert loose.min() >= 0 and loose.max() <= 1 and tight.min() >= 0 and tight.max() <= 1
    inactive = w == 0
    assert tight[inactive].mean() < loose[inactive].mean()


@pytest.mark.parametrize("with_mlp", [False, True])
def test_onnx_export_computes_what_numpy_computes(tmp_path, with_mlp):
    x, w = linear_rig_data(800, noise=0.1)
    solve = BlendSolve.fit(x, w)
    mlp = MLP.initialise(w.shape[1], w.shape[1], MLPConfig(hidden=16)) if with_mlp else None
    names_in, names_out = [f"c{i}" for i in range(x.shape[1])], [f"s{i}" for i in range(w.shape[1])]
    path = save_mapper(mlp, tmp_path / "m.onnx", names_in, names_out, {"regressor": "test"}, solve)
    onnx.checker.check_model(onnx.load(str(path)))
    mapper = load_onnx_mapper(path)
    expected = solve.solve(x[:50])
    if mlp is not None:
        expected = mlp.predict(expected)
    got = np.stack([mapper.run(row) for row in x[:50]])
    assert np.abs(got - expected).max() < 1e-3
