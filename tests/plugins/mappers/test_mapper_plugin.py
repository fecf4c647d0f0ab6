"""A rig-specific mapper shipped as its own plugin package (tests/data/example_rig_plugin), installed by the test.

The package is installed the way pip lays it out: the module folder plus a dist-info whose
entry_points.txt is generated from the package's own pyproject.toml, on a temporary path.
"""

import importlib
import shutil
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from facegraph.engine import build_graph
from facegraph.engine.registry import load_registry
from facegraph.engine.testing import TESTING_TYPES, source
from facegraph.values.arkit import NAMES
from tests.conftest import run_facegraph
from tests.support import FACS50, REPO
from tests.support.mappers import expression

PACKAGE = REPO / "tests" / "data" / "example_rig_plugin"


def install(target: Path) -> Path:
    """Copy the package and write its dist-info (METADATA + entry points from pyproject) into `target`."""
    project = tomllib.loads((PACKAGE / "pyproject.toml").read_text())["project"]
    shutil.copytree(PACKAGE / "facegraph_example_rig", target / "facegraph_example_rig")
    info = target / f"{project['name'].replace('-', '_')}-{project['version']}.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {project['name']}\nVersion: {project['version']}\n")
    lines = ["[facegraph]"] + [f"{k} = {v}" for k, v in project["entry-points"]["facegraph"].items()]
    (info / "entry_points.txt").write_text("\n".join(lines) + "\n")
    return target


@pytest.fixture
def installed(tmp_path, monkeypatch):
    site = install(tmp_path / "site")
    monkeypatch.syspath_prepend(str(site))
    importlib.invalidate_caches()
    yield site
    sys.modules.pop("facegraph_example_rig.nodes", None)
    sys.modules.pop("facegraph_example_rig", None)


def test_installed_character_is_listed_and_described(installed):
    env = {"PYTHONPATH": str(installed)}
    listed = run_facegraph("nodes", env=env)
    assert listed.returncode == 0 and "examplerig.fox" in listed.stdout, listed.stderr
    described = run_facegraph("describe", "examplerig.fox", env=env)
    assert "plugin: example_rig (facegraph-example-rig)" in described.stdout


def test_installed_character_maps_blendshapes_in_a_graph(installed):
    registry = load_registry()
    assert "examplerig.fox" in registry.types
    x = np.zeros(len(NAMES), np.float32)
    x[NAMES.index("jawOpen")] = 0.5
    x[NAMES.index("browInnerUp")] = 0.4
    graph = build_graph({"version": 1, "nodes": [
        source("src", [expression(x, names=NAMES)], "Expression"),
        {"id": "fox", "type": "examplerig.fox", "inputs": {"expression": "src.out"}},
        {"id": "out", "type": "testing.collect", "inputs": {"in": "fox.weights"}},
    ]}, registry=registry, extra_types=TESTING_TYPES)
    assert graph.run().exit_code == 0
    weights = graph.nodes["out"].received[0].value
    assert weights.names == ("Fox_MouthOpen", "Fox_Grin", "Fox_EarsUp", "Fox_Blink")
    np.testing.assert_allclose(weights.values, [0.6, 0.0, 0.6, 0.0], atol=1e-6)


def test_character_refuses_another_regressor(installed):
    from facegraph.engine.errors import GraphError

    registry = load_registry()
    from facegraph.engine import Input, Node, Output
    from facegraph.values.ports import EXPRESSION

    class Other(Node):
        """A regressor of another coefficient set."""

        type_name = "fake.deep3d"
        inputs = {"in": Input()}
        outputs = {"expression": Output(EXPRESSION.of("deep3d.bfm09_expression64"))}

    with pytest.raises(GraphError, match=r"expected Expression\[mediapipe.blendshapes52\], found "
                                         r"Expression\[deep3d.bfm09_expression64\]"):
        build_graph({"version": 1, "nodes": [
            source("src", [], "Expression"),
            {"id": "d3", "type": "fake.deep3d", "inputs": {"in": "src.out"}},
            {"id": "fox", "type": "examplerig.fox", "inputs": {"expression": "d3.expression"}},
        ]}, registry=registry, extra_types=[*TESTING_TYPES, Other])


def test_a_third_party_regressor_is_a_node_and_a_training_stage1(installed, tmp_path):
    from facegraph.plugins.training.stage1 import resolve

    registry = load_registry()
    assert "regressor.mouth_ratios" in registry.types and "mouth_ratios" in registry.regressors
    assert registry.origin["regressor.mouth_ratios"] == "example_regressor (facegraph-example-rig)"
    info = resolve("mouth_ratios", gain=2.0)
    assert info.coefficient_set == "example.mouth3" and info.names == ("lipGap", "mouthWidth", "cornerLift")
    env = {"PYTHONPATH": str(installed)}
    out = tmp_path / "m.onnx"
    done = run_facegraph("rig", "train", str(FACS50), "--regressor", "mouth_ratios", "--samples", "60",
                         "--workers", "1", "--epochs", "5", "--no-augment", "--out", str(out), "--quiet", env=env)
    assert done.returncode == 0, done.stderr
    from facegraph.plugins.mappers.mapper_files import load_onnx_mapper

    mapper = load_onnx_mapper(str(out))
    assert mapper.regressor == "example.mouth3" and tuple(mapper.input_names) == info.names
