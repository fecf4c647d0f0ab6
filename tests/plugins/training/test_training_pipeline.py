"""Stage-2 training end to end: `rig train` / `rig eval`, the geometric fast path, the Maya route (fake port).

Small runs (a few hundred samples, few epochs) on the facs50 sample rig: they check behaviour
(files, metadata, report fields, a mapper that beats the trivial predictor), not final accuracy;
the full 20,000-sample run is the documented command in the README.
"""

from __future__ import annotations

import io
import json

import numpy as np
import onnx
import pytest

from facegraph.values.arkit import NAMES, SET_NAME
from facegraph.plugins.mappers.mapper_files import load_onnx_mapper
from facegraph.plugins.net.maya_port import number
from facegraph.plugins.rigs.rig import load_rig
from facegraph.plugins.training.dataset import build_features, landmark_pixels
from facegraph.plugins.training.step_progress import Progress
from facegraph.plugins.training.stage1 import Stage1, resolve
from facegraph.plugins.training.trainer import DataOptions, DataSet, make_dataset
from tests.fakes.rendering_maya import rendering_maya_server
from tests.support import FACS50, REPO, facs50_geometry
from tests.support.face import model_ready


@pytest.fixture(scope="module", autouse=True)
def model():
    return model_ready()


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """One small builtin-route training run through the CLI (2 worker processes), shared by several tests."""
    from facegraph.engine.cli.main import main

    folder = tmp_path_factory.mktemp("train")
    out = folder / "m.onnx"
    code = main(["rig", "train", str(FACS50), "--samples", "400", "--epochs", "60", "--out", str(out),
                 "--save-data", str(folder / "data.npz"), "--workers", "2", "--performers", "1", "--quiet"])
    assert code == 0
    return folder, out, json.loads((folder / "report.json").read_text())


def test_train_writes_a_mapper_that_mapper_mlp_accepts(trained, rig):
    folder, out, report = trained
    from facegraph.plugins.face.regressor_appearance import LOOK_NAMES
    from facegraph.plugins.face.regressor_geometry import OFFSET_NAMES

    mapper = load_onnx_mapper(out)
    assert mapper.regressor == "facegraph.geometry478+appearance"   # the default stage 1: offsets + appearance
    assert mapper.input_names == OFFSET_NAMES + LOOK_NAMES and mapper.output_names == rig.names
    meta = {p.key: p.value for p in onnx.load(str(out)).metadata_props}
    assert meta["rig"] == "facs50" and meta["stage1"] == "regressor.appearance" and meta["renderer"] == "builtin"
    assert meta["mirror"] == "true" and report["mirror"] is True and mapper.trained_mirror is True   # the default
    ops = [n.op_type for n in onnx.load(str(out)).graph.node]
    # the default mapper: the blendshape solve (Gemm, warm start, 100 projected-gradient steps),
    # then the paper's network
    assert ops[:3] == ["Gemm", "MatMul", "Clip"] and ops[-4:] == ["Gemm", "LeakyRelu", "Gemm", "Clip"]
    assert ops.count("Clip") == 1 + 100 + 1 and meta["mapper"] == "solve+mlp"
    data = DataSet.load(folder / "data.npz")
    assert data.features.shape == (report["samples"]["used"], 3198) and data.weights.shape[1] == 50
    # on varied people (the default), four samples a person and a view; scored on held-out people too
    assert report["people"]["strength"] == 1.0 and report["people"]["samples_per_person"] == 4
    assert 2.0 < report["people"]["moved_rms_percent"] < 3.0 and report["performers"]["samples"] == 100
    assert len(report["performers"]["per_person_mae_active"]) == 1 and "solve_alone" in report["performers"]
    assert (folder / "report.png").stat().st_size > 10_000
    same_view = data.views.reshape(-1, 4, data.views.shape[1]) if len(data.views) % 4 == 0 else None
    if same_view is not None:   # no face dropped: each person's four samples share a view
        assert np.allclose(same_view, same_view[:, :1], equal_nan=True)
    # augmented: a quarter of the samples frontal, the rest with a head turn, framing and light of their own
    assert data.views.shape == (report["samples"]["used"], 11) and 0.1 < data.views[:, 10].mean() < 0.45
    assert np.abs(data.views[:, 0]).max() > 10 and np.abs(data.views[:, 0]).max() <= 15
    conditions = report["held_out"]["by_condition"]
    assert {"frontal", "yaw_over_10", "side_light_over_30"} <= set(conditions)
    assert sum(c["samples"] for c in conditions.values()) >= report["held_out"]["samples"]


@pytest.mark.parametrize("kind, ops", [("mlp", ["Gemm", "LeakyRelu", "Gemm", "Clip"]), ("solve", None)])
def test_train_mapper_kinds_from_the_saved_data(trained, tmp_path, cli, kind, ops):
    folder, _, report = trained
    out = tmp_path / f"{kind}.onnx"
    code, _, err = cli("rig", "train", FACS50, "--data", str(folder / "data.npz"), "--mapper", kind,
                       "--epochs", "30", "--out", str(out), "--quiet")
    assert code == 0, err
    graph_ops = [n.op_type for n in onnx.load(str(out)).graph.node]
    if ops:
        assert graph_ops == ops                                       # the paper's network alone
    else:
        assert "LeakyRelu" not in graph_ops and graph_ops[-1] == "Clip"
    written = json.loads((tmp_path / "report.json").read_text())
    assert written["model"]["kind"] == kind and written["held_out"]["samples"] == report["held_out"]["samples"]
    mapper = load_onnx_mapper(out)
    assert mapper.run(np.zeros(3198, np.float32)).shape == (50,)


def test_report_counts_rejections_drops_and_times(trained):
    _, _, report = trained
    s = report["samples"]
    assert s["requested"] == 400 and s["drawn"] == 400 + s["rejected_by_rules"] and s["rejected_by_rules"] > 0
    assert s["rejection_rate"] == pytest.approx(s["rejected_by_rules"] / s["drawn"], abs=1e-4)
    assert s["used"] == 400 - s["no_face_dropped"] == s["train"] + s["validation"] + s["test"]
    assert set(report["seconds"]) >= {"sample", "features", "samples_per_s", "train", "export", "total"}
    held = report["held_out"]
    assert set(held["per_shape_mae"]) == set(held["per_shape_mae_active"]) == set(load_rig(FACS50).names)
    assert set(held["shapes_poorly_read"]) <= set(held["per_shape_mae"])
    assert held["samples"] == s["test"]
    # it learned something: better than predicting each shape's training mean
    assert held["mae"] < held["baseline_mean_mae"]


def test_eval_reports_mae_on_fresh_renders(trained, cli):
    _, out, report = trained
    code, stdout, err = cli("rig", "eval", FACS50, out, "--samples", "40", "--workers", "1", "--quiet")
    assert code == 0, err
    result = json.loads(stdout)
    assert result["samples"]["requested"] == 40 and result["held_out"]["samples"] == result["samples"]["used"]
    assert result["seed"] != 0                                          # not the training samples
    assert 0 < result["held_out"]["mae"] < result["held_out"]["baseline_zeros_mae"] * 3
    code, stdout, err = cli("rig", "eval", FACS50, out, "--samples", "20", "--workers", "1", "--quiet", "--yaw", "15")
    turned = json.loads(stdout)
    assert code == 0 and turned["held_out"]["by_condition"]["yaw_over_10"]["samples"] == turned["samples"]["used"]
    code, stdout, err = cli("rig", "eval", FACS50, out, "--samples", "20", "--workers", "1", "--quiet",
                            "--neutral", "generic")
    generic = json.loads(stdout)
    assert code == 0 and generic["held_out"]["mae"] != result["held_out"]["mae"]



def test_eval_on_other_people_writes_its_picture(trained, cli, tmp_path):
    """rig eval takes the mapper's stage 1 (appearance) by itself; --people scores held-out people."""
    _, out, _ = trained
    code, stdout, err = cli("rig", "eval", FACS50, out, "--samples", "16", "--workers", "1", "--quiet",
                            "--people", "1", "--json", tmp_path / "eval.json")
    assert code == 0, err
    result = json.loads(stdout)
    assert result["people"]["stream"] == 0x9E1 and result["people"]["strength"] == 1.0   # the performers' stream
    assert (tmp_path / "eval.png").stat().st_size > 10_000
    code, _, err = cli("rig", "eval", FACS50, out, "--samples", "4", "--workers", "1", "--quiet", "--regressor",
                       "geometry")
    assert code == 1 and "trained on 'facegraph.geometry478+appearance'" in err


def test_eval_refuses_a_mapper_of_another_rig(tmp_path, trained, cli):
    _, out, _ = trained
    other = tmp_path / "rig.yaml"
    text = FACS50.read_text().replace("name: facs50", "name: other").replace("- name: gazeDown", "- name: gazeDn")
    text = text.replace("[gazeUp, gazeDown]", "[gazeUp, gazeDn]")
    facs50_geometry(tmp_path)
    other.write_text(text)
    code, _, err = cli("rig", "eval", other, out, "--samples", "5", "--quiet")
    assert code != 0 and "not rig 'other'" in err and len(err.strip().splitlines()) == 1


def test_unknown_regressor_is_one_line(cli, tmp_path):
    code, _, err = cli("rig", "train", FACS50, "--regressor", "blendshape", "--out", tmp_path / "m.onnx")
    assert code != 0 and "did you mean 'blendshapes'" in err and "Traceback" not in err


def test_geometric_fast_path_feeds_projected_mesh_landmarks(rig):
    info = resolve("blendshapes")
    weights = np.zeros((3, len(rig.names)), np.float32)
    weights[1, rig.names.index("AU26")] = 1.0                         # jaw drop
    weights[2, rig.names.index("AU12_L")] = weights[2, rig.names.index("AU12_R")] = 1.0   # smile
    feats = build_features(rig, weights, info, "geometric")
    assert feats.found.all() and feats.features.shape == (3, 52)
    jaw, smile = NAMES.index("jawOpen"), NAMES.index("mouthSmileLeft")
    assert feats.features[1, jaw] > feats.features[0, jaw] + 0.1
    assert feats.features[2, smile] > feats.features[0, smile] + 0.1
    # the same landmarks the face mesh model finds on the render, within a few pixels
    from facegraph.plugins.rigs.render import Renderer

    renderer = Renderer.for_rig(rig, 256)
    stage1 = Stage1(info)
    faces = stage1.tracker.process(renderer.render(weights[1]))
    found = faces[0].landmarks[:, :2] * 256
    projected = landmark_pixels(rig, renderer, weights[1])[:, :2]
    assert np.median(np.linalg.norm(found - projected, axis=1)) < 8.0


def test_geometric_fast_path_needs_a_landmark_map(rig, tmp_path, cli):
    text = FACS50.read_text()
    start = text.index("landmarks:")
    end = text.index("maya:")
    other = tmp_path / "rig.yaml"
    facs50_geometry(tmp_path)
    other.write_text(text[:start] + text[end:])
    code, _, err = cli("rig", "train", other, "--renderer", "geometric", "--samples", "10", "--out", tmp_path / "m.onnx")
    assert code != 0 and "needs a 'landmarks' map" in err


def test_maya_route_drives_the_command_port_and_matches_the_builtin_renderer(rig):
    options = dict(samples=12, seed=5, workers=1, progress=False, regressor="blendshapes")
    builtin = make_dataset(rig, DataOptions(renderer="builtin", augment=False, **options))
    with rendering_maya_server(rig) as maya:
        via_maya = make_dataset(rig, DataOptions(renderer="maya", maya_port=maya.port, maya_camera="front", **options))
        messages, cmds = list(maya.messages), maya.cmds
    np.testing.assert_array_equal(via_maya.weights, builtin.weights)
    # Maya gets each weight as 6 significant digits (maya_port.number); the built-in renderer at those
    # weights gives the same images (PNG is lossless), so the same stage-1 data set.
    sent = np.array([[float(number(v)) for v in row] for row in builtin.weights], np.float32)
    same = build_features(rig, sent, resolve("blendshapes"), "builtin", workers=1, mirror=True)   # as make_dataset
    np.testing.assert_array_equal(via_maya.features, same.features)
    assert messages[0] == "cmds.objExists('facs50_blendShape')"
    assert messages[1] == "(cmds.lookThru('front'),'fg:ok')[-1]" and cmds.cameras == ["front"]
    assert len(cmds.playblasts) == 12
    blasts = [m for m in messages if "playblast" in m]
    assert len(blasts) == 12 and "format='image',compression='png'" in blasts[0]
    assert "widthHeight=[256,256]" in blasts[0] and "completeFilename='" in blasts[0]
    sets = [c for c in cmds.calls if c[0] == "setAttr"]
    assert len(sets) == 12 * 50                                         # every weight, every sample
    last = {plug: v for _, plug, v in sets[-50:]}
    for name, w in zip(rig.names, builtin.weights[-1]):
        assert last[f"facs50_blendShape.{name}"] == pytest.approx(float(w), abs=1e-6)


def test_maya_route_reports_a_missing_node(rig):
    from facegraph.plugins.training.maya_render import MayaRenderError

    with rendering_maya_server(rig) as maya:
        maya.cmds.nodes = {"other_bs": ["x"]}
        with pytest.raises(MayaRenderError, match="no node 'facs50_blendShape'"):
            make_dataset(rig, DataOptions(renderer="maya", samples=2, maya_port=maya.port, progress=False))


def test_maya_route_reports_a_closed_port(rig):
    from facegraph.plugins.training.maya_render import MayaRenderError

    server = rendering_maya_server(rig).start()
    port = server.port
    server.stop()
    with pytest.raises(MayaRenderError, match="commandPort"):
        make_dataset(rig, DataOptions(renderer="maya", samples=2, maya_port=port, progress=False))


def test_progress_lines_when_not_a_terminal():
    stream = io.StringIO()
    progress = Progress("render", 10, stream=stream, every=0.0)
    for i in range(1, 11):
        progress.update(i, "x")
    progress.finish("done")
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("render: 1/10 (10%)") and lines[-2].startswith("render: 10/10 (100%)")
    assert lines[-1].startswith("render: done in") and "\r" not in stream.getvalue()


def test_retrain_from_a_saved_data_set(trained, tmp_path, cli):
    folder, _, first = trained
    out = tmp_path / "again.onnx"
    code, stdout, err = cli("rig", "train", FACS50, "--data", folder / "data.npz", "--epochs", "5", "--hidden", "100",
                            "--activation", "relu", "--no-clamp", "--out", out, "--quiet")
    assert code == 0, err
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["samples"]["used"] == first["samples"]["used"] and report["data_from"].endswith("data.npz")
    assert report["model"] == {**report["model"], "hidden": 100, "activation": "relu", "clamp": False}
    assert [n.op_type for n in onnx.load(str(out)).graph.node][-3:] == ["Gemm", "Relu", "Gemm"]
    assert "wrote" in stdout and "held-out MAE" in stdout


def test_the_reading_follows_the_mapper_and_a_data_set_keeps_its_own(trained, tmp_path, cli):
    folder, out, _ = trained
    code, stdout, _ = cli("rig", "eval", FACS50, out, "--samples", "6", "--workers", "1", "--quiet")
    assert code == 0 and json.loads(stdout)["mirror"] is True          # as the mapper's metadata says
    code, stdout, _ = cli("rig", "eval", FACS50, out, "--samples", "6", "--workers", "1", "--quiet", "--no-mirror")
    assert code == 0 and json.loads(stdout)["mirror"] is False
    code, _, err = cli("rig", "train", FACS50, "--data", folder / "data.npz", "--no-mirror", "--out", tmp_path / "m.onnx")
    assert code == 1 and err.strip() == (f"facegraph: --data {folder / 'data.npz'}: its renders were read with mirror "
                                         "averaging; leave out --no-mirror, or render them again")
    code, _, _ = cli("rig", "train", FACS50, "--samples", "60", "--workers", "1", "--epochs", "2", "--no-mirror",
                     "--out", tmp_path / "once.onnx", "--quiet")
    assert code == 0 and load_onnx_mapper(tmp_path / "once.onnx").trained_mirror is False


def test_the_pool_workers_read_as_they_are_told(rig):
    """Chunks rendered by the worker processes read with mirror averaging as one process does, not once."""
    from facegraph.plugins.training.sampling import sample_weights
    from facegraph.plugins.training.stage1 import resolve

    weights = sample_weights(rig.names, rig.rules, 40, 3, max_active=6, threshold=rig.threshold).weights
    info = resolve("geometry")
    pooled = build_features(rig, weights, info, "builtin", workers=2, mirror=True)
    alone = build_features(rig, weights, info, "builtin", workers=1, mirror=True)
    once = build_features(rig, weights, info, "builtin", workers=1, mirror=False)
    np.testing.assert_array_equal(pooled.features, alone.features)
    assert np.abs(alone.features - once.features).mean() > 1e-3


def test_a_data_set_of_another_rig_is_refused(trained, tmp_path, cli):
    folder, _, _ = trained
    data = DataSet.load(folder / "data.npz")
    data.meta["shapes"] = data.meta["shapes"][:-1] + ["other"]
    data.save(tmp_path / "other.npz")
    code, _, err = cli("rig", "train", FACS50, "--data", tmp_path / "other.npz", "--out", tmp_path / "m.onnx")
    assert code != 0 and "not this rig (facs50)" in err


def test_ablation_benchmark_prints_every_setting_as_json(trained, capsys):
    import importlib.util

    folder, _, _ = trained
    path = REPO / "benchmarks" / "ablation.py"
    spec = importlib.util.spec_from_file_location("ablation", path)
    ablation = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ablation)
    assert ablation.main(["--data", str(folder / "data.npz"), "--epochs", "2"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [s["name"] for s in out["settings"]] == [s["name"] for s in ablation.SETTINGS]
    assert out["best"]["mae"] == min(s["mae"] for s in out["settings"])
    assert out["references"]["linear_least_squares_clamped"]["mae"] > 0


def test_a_graph_on_a_folder_of_renders_reproduces_rig_eval(trained, rig, tmp_path, monkeypatch):
    """No train/serve skew: stills_to_rig.yaml on the renders `rig eval` scores gives its numbers within 0.01."""
    import cv2

    from facegraph.engine import load_graph
    from facegraph.plugins.rigs.render import Renderer
    from facegraph.plugins.training.sampling import sample_weights
    from facegraph.plugins.training.trainer import EvalOptions, evaluate

    _, out, _ = trained
    options = EvalOptions(samples=24, workers=1, progress=False)
    report = evaluate(rig, str(out), options)
    drawn = sample_weights(rig.names, rig.rules, options.samples, options.seed, max_active=options.max_active,
                           threshold=rig.threshold).weights
    renderer = Renderer.for_rig(rig, options.size)
    folder = tmp_path / "renders"
    folder.mkdir()
    for i, w in enumerate(drawn):
        cv2.imwrite(str(folder / f"{i:03d}.png"), renderer.render(w))
    cv2.imwrite(str(tmp_path / "neutral.png"), renderer.render(np.zeros(len(rig.names), np.float32)))
    monkeypatch.chdir(REPO)
    result = load_graph("graphs/stills_to_rig.yaml", [f"src.path={folder}", f"rig.model={out}",
                                                      f"expr.neutral_image={tmp_path / 'neutral.png'}",
                                                      f"out.path={tmp_path / 'w.jsonl'}"]).run()
    assert result.exit_code == 0, result.message
    lines = [json.loads(line) for line in (tmp_path / "w.jsonl").read_text().splitlines()]
    assert len(lines) == options.samples == report["samples"]["used"]
    predicted = np.array([[line["value"][n] for n in rig.names] for line in lines])
    errors = np.abs(predicted - drawn)
    assert abs(errors.mean() - report["held_out"]["mae"]) <= 0.01
    active = drawn > rig.threshold
    assert abs(errors[active].mean() - report["held_out"]["mae_active"]) <= 0.01


def test_a_rig_whose_neutral_shows_no_face_is_one_line_not_a_hang(tmp_path, cli):
    """A worker whose set-up fails reports it through its first task (a Pool respawns failed initialisers forever)."""
    import re

    text = re.sub(r"\nrender:.*", "", FACS50.read_text())
    facs50_geometry(tmp_path)
    rig = tmp_path / "tiny.yaml"
    rig.write_text(text + "\nrender: {fill: 0.03}\n")          # a face 8 px wide: nothing to track
    code, _, err = cli("rig", "train", rig, "--samples", "80", "--workers", "2", "--out", tmp_path / "m.onnx",
                       "--quiet")
    assert code == 1 and "finds no face on the rig's neutral render" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_bad_people_and_performers_values_are_one_line_before_any_work(tmp_path, cli):
    for flag, value, message in (("--performers", "-1", "--performers: expected 0 or more, found -1"),
                                 ("--people", "5", "--people: expected a strength in 0..3")):
        code, _, err = cli("rig", "train", FACS50, flag, value, "--out", tmp_path / "m.onnx", "--quiet")
        assert code == 1 and message in err and "Traceback" not in err and not (tmp_path / "m.onnx").exists()
