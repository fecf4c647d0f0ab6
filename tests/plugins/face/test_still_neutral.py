"""A still's own neutral (plugins/face/still_neutral.py): identity and expression fitted apart."""

from __future__ import annotations

import numpy as np
import pytest

from facegraph.values.face import FaceLandmarks
from facegraph.plugins.face.regressor import FaceInput
from facegraph.plugins.face.regressor_geometry import OFFSET_NAMES, GeometryRegressor
from facegraph.plugins.face.still_neutral import DEFAULT_PATH, StillNeutral, build_still_neutral


def synthetic(rng, d=60, people=400, expressions=1500):
    """Identity in a smooth low-rank space, expressions local to a few coordinates: the two separable."""
    identity_basis = rng.normal(size=(d, 4))
    identities = rng.normal(size=(people, 4)) @ identity_basis.T + 0.5
    local = np.zeros((expressions, d))
    for row in local:
        k = rng.integers(0, d - 3)
        row[k:k + 3] = rng.uniform(0, 2, 3)
    return identity_basis, identities, local


def test_the_fit_recovers_the_identity_a_still_hides_under_its_expression():
    rng = np.random.default_rng(0)
    basis, identities, expressions = synthetic(rng)
    model = build_still_neutral(identities, expressions, rank=8)
    person = rng.normal(size=4) @ basis.T + 0.5
    expression = np.zeros(len(person))
    expression[10:13] = 1.5
    neutral = model.estimate(person + expression)
    # the expression is read against the fitted neutral almost as against the true one
    assert np.abs(neutral - person).mean() < 0.2 * np.abs(person - identities.mean(0)).mean()
    assert np.abs((person + expression - neutral) - expression).max() < 0.5


def test_the_model_saves_and_loads_and_refuses_a_broken_file(tmp_path):
    rng = np.random.default_rng(1)
    _, identities, expressions = synthetic(rng)
    model = build_still_neutral(identities, expressions, rank=5)
    model.save(tmp_path / "m.npz")
    again = StillNeutral.load(tmp_path / "m.npz")
    g = rng.normal(size=identities.shape[1])
    assert np.allclose(again.estimate(g), model.estimate(g), atol=1e-4)
    np.savez(tmp_path / "bad.npz", mean=model.mean, centre=model.centre[:3], basis=model.basis, gain=model.gain)
    with pytest.raises(ValueError, match="inconsistent shapes"):
        StillNeutral.load(tmp_path / "bad.npz")


def test_the_shipped_model_is_for_the_face_mesh_offsets():
    model = StillNeutral.load(DEFAULT_PATH)
    assert model.mean.shape == (len(OFFSET_NAMES),) and 0 < model.basis.shape[1] <= 60


@pytest.mark.requires_model
def test_a_still_with_no_neutral_is_read_against_its_fitted_neutral():
    from tests.support.face import portrait
    from facegraph.plugins.training.stage1 import Stage1

    face = Stage1.create("geometry").face_input(portrait())
    fitted = GeometryRegressor(GeometryRegressor.config(pose=False), "image", "geo").run(face)
    generic = GeometryRegressor(GeometryRegressor.config(pose=False, still_neutral=False), "image", "geo").run(face)
    assert fitted.meta["neutral"] == "fitted" and generic.meta["neutral"] == "generic"
    # the person's face shape no longer reads as expression: far smaller offsets
    assert np.abs(fitted.values).mean() < 0.85 * np.abs(generic.values).mean()   # measured 5.0 against 6.5
    points = FaceLandmarks(face.landmarks.points, 1.0)
    again = GeometryRegressor(GeometryRegressor.config(pose=False), "image", "geo").run(
        FaceInput(None, points, None, face.image_size))
    assert np.allclose(again.values, fitted.values)
