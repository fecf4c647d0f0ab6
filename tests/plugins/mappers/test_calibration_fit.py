"""Performer calibration of a solve mapper: the fit (adapt.py), its file (calibration.py), mapper.mlp `calibration`."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from facegraph.engine.errors import ConfigError
from facegraph.engine.testing import run_node
from facegraph.plugins.mappers import adapt, calibration
from facegraph.plugins.mappers.mapper_files import MapperFileError, load_onnx_mapper, mapper_from_model
from facegraph.plugins.mappers.mlp import MlpMapper
from facegraph.plugins.training.trainer import error_report
from tests.support.mappers import expression
from tests.support.calibration import (INPUTS, REGRESSOR, SHAPES, holds, person, poses,
                                                      sparse_weights, trained_face, write_mapper)

PROMPTED = ["jaw open", "smile", "eyes closed"]   # calibration_helpers.poses' default


@pytest.fixture
def mapper(tmp_path):
    path = tmp_path / "mapper.onnx"
    write_mapper(path, trained_face())
    return str(path)


def calibrated(mapper_path: str, adaptation: adapt.Adaptation):
    model, _ = calibration.read_model(mapper_path)
    solve = calibration.trained_solve(model, mapper_path)
    return mapper_from_model(model, mapper_path, "auto", adapt.calibrated_constants(solve, adaptation))


def scores(mapper_file, face, rng, count: int = 300) -> float:
    w = sparse_weights(count, rng)
    pred = np.stack([mapper_file.run(x) for x in face.read(w, rng)])
    return error_report(pred, w, SHAPES, 0.05)["mae_active"]


def test_an_adaptation_that_changes_nothing_gives_back_the_trained_mapper(mapper):
    x = np.random.default_rng(3).normal(0, 1, (20, len(INPUTS))).astype(np.float32)
    same = calibrated(mapper, adapt.Adaptation(np.zeros(len(SHAPES)), {}))
    plain = load_onnx_mapper(mapper)
    np.testing.assert_allclose([same.run(r) for r in x], [plain.run(r) for r in x], atol=2e-4)


def test_a_person_whose_shapes_move_otherwise_is_read_better_and_only_prompted_rows_change(mapper):
    rng = np.random.default_rng(5)
    model, _ = calibration.read_model(mapper)
    solve = calibration.trained_solve(model, mapper)
    chosen = poses(mapper)
    prompted = sorted({i for p in chosen for i in p.indices})
    them = person(trained_face(), {k: 0.45 for k in prompted})   # their jaw, smile, blink move less
    neutral, readings = holds(them, chosen, rng)
    fitted = adapt.fit_performer(solve, neutral, readings)
    assert sorted(fitted.directions) == prompted             # cheekPuff, mouthPucker, ... keep the trained rows
    assert [r["pose"] for r in fitted.report] == ["neutral", *PROMPTED]
    before = scores(load_onnx_mapper(mapper), them, np.random.default_rng(9))
    after = scores(calibrated(mapper, fitted), them, np.random.default_rng(9))
    assert after < before - 0.01, (before, after)   # 0.214 -> 0.195 here: conservative by design (adapt.py)


def test_the_trained_face_itself_comes_out_about_the_same(mapper):
    rng = np.random.default_rng(6)
    model, _ = calibration.read_model(mapper)
    solve = calibration.trained_solve(model, mapper)
    neutral, readings = holds(trained_face(), poses(mapper), rng)
    fitted = adapt.fit_performer(solve, neutral, readings)
    before = scores(load_onnx_mapper(mapper), trained_face(), np.random.default_rng(9))
    after = scores(calibrated(mapper, fitted), trained_face(), np.random.default_rng(9))
    assert after <= before + 0.01, (before, after)


def test_a_pose_held_still_at_neutral_is_not_enough_movement(mapper):
    rng = np.random.default_rng(7)
    model, _ = calibration.read_model(mapper)
    solve = calibration.trained_solve(model, mapper)
    neutral, readings = holds(trained_face(), poses(mapper, ["jaw open"]), rng)
    assert adapt.moved_enough(solve, neutral, readings[0])
    still = adapt.PoseReading("jaw open", readings[0].shapes, trained_face().read(np.zeros((5, len(SHAPES))), rng))
    assert not adapt.moved_enough(solve, neutral, still)


def test_a_mapper_without_a_solve_cannot_be_calibrated(tmp_path):
    from tests.support.mappers import random_mlp

    path = tmp_path / "mlp.onnx"
    random_mlp(path)
    model, _ = calibration.read_model(str(path))
    with pytest.raises(MapperFileError, match="has no blendshape solve"):
        calibration.trained_solve(model, str(path))


# --- the file, and mapper.mlp's `calibration` ------------------------------------------------
def save_for(mapper_path: str, folder, name: str = "me"):
    rng = np.random.default_rng(11)
    model, digest = calibration.read_model(mapper_path)
    solve = calibration.trained_solve(model, mapper_path)
    chosen = poses(mapper_path)
    them = person(trained_face(), {k: 0.45 for p in chosen for k in p.indices})
    fitted = adapt.fit_performer(solve, *holds(them, chosen, rng))
    calibration.save(folder, name, mapper_path, calibration.identity(model, digest), fitted, 0.01)
    return them


def test_mapper_mlp_loads_the_saved_calibration_and_its_weights_change(mapper, tmp_path):
    them = save_for(mapper, tmp_path)
    smile = np.zeros((1, len(SHAPES)))
    smile[0, 1:3] = 0.8                       # their full smile: the trained mapper reads it as less
    face = expression(them.read(smile, np.random.default_rng(0))[0], names=INPUTS, regressor=REGRESSOR)
    plain = run_node(MlpMapper, {"model": mapper}, [face], input_type="Expression").values[0]
    mine = run_node(MlpMapper, {"model": mapper, "calibration": "me", "dir": str(tmp_path)}, [face],
                    input_type="Expression").values[0]
    assert plain.names == mine.names == SHAPES
    assert np.abs(mine.values - smile[0]).sum() < np.abs(plain.values - smile[0]).sum() - 0.05, (plain, mine)
    saved = json.loads((tmp_path / "me.mapper.json").read_text())
    assert saved["mapper"]["rig"] == "test" and len(saved["mapper"]["sha256"]) == 64
    assert set(saved["directions"]) == {"jawOpen", "mouthSmileLeft", "mouthSmileRight", "eyeBlinkLeft", "eyeBlinkRight"}


def _config(**values):
    base = {"model": "", "backend": "auto", "calibration": "", "dir": "", "face": "largest", "control_port": 0,
            "control_host": "127.0.0.1", "control_allow": []}
    return SimpleNamespace(**{**base, **values})


def test_a_calibration_of_another_mapper_is_refused_in_one_line(mapper, tmp_path):
    other = tmp_path / "other.onnx"
    write_mapper(other, trained_face(seed=4), seed=4)
    save_for(str(other), tmp_path)
    with pytest.raises(ConfigError) as info:
        MlpMapper.check_config(_config(model=mapper, calibration="me", dir=str(tmp_path)))
    text = str(info.value)
    assert "'calibration'" in text and "was fitted for another mapper (other.onnx of rig test" in text
    assert "\n" not in text


@pytest.mark.parametrize("content, words", [
    ("{not json", "is unreadable"),
    ('{"format": "facegraph.calibration"}', "is not a facegraph mapper calibration"),
    (None, "no mapper calibration 'me'"),
])
def test_a_missing_or_broken_calibration_file_is_one_line(mapper, tmp_path, content, words):
    if content is not None:
        (tmp_path / "me.mapper.json").write_text(content)
    with pytest.raises(ConfigError, match=words) as info:
        MlpMapper.check_config(_config(model=mapper, calibration="me", dir=str(tmp_path)))
    assert "\n" not in str(info.value)


def test_a_calibration_with_wrong_rows_is_refused(mapper, tmp_path):
    save_for(mapper, tmp_path)
    path = tmp_path / "me.mapper.json"
    data = json.loads(path.read_text())
    data["directions"]["jawOpen"] = data["directions"]["jawOpen"][:3]
    path.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match="directions: 'jawOpen' is not a shape of .* with 8 finite numbers"):
        MlpMapper.check_config(_config(model=mapper, calibration="me", dir=str(tmp_path)))


def test_swapping_to_a_file_the_calibration_was_not_fitted_for_maps_it_uncalibrated(mapper, tmp_path):
    import threading

    other = tmp_path / "other.onnx"
    write_mapper(other, trained_face(seed=4), seed=4)
    save_for(mapper, tmp_path)
    node = MlpMapper("rig", _config(model=mapper, calibration="me", dir=str(tmp_path)))
    node._lock = threading.Lock()
    node._set(MlpMapper.load_file(node.config, mapper))
    assert "uncalibrated (calibration 'me' is for another mapper)" in node.swap(str(other))
    with pytest.raises(MapperFileError, match="was fitted for another mapper"):
        node.calibrate("me")   # the running file is now the other one
    node.swap(mapper)
    assert node.calibrate("me") == f"now mapping with {mapper}, calibrated to 'me'"
