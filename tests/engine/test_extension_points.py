"""Hooks beyond node types: CLI commands, port types, model-store entries; misspelt hooks; plugin env vars."""

import ast
import importlib
import subprocess

import pytest

from facegraph.engine import models
from facegraph.plugins.face.mediapipe.bundle import MODEL_NAME
from facegraph.engine.ports import port_type_named
from facegraph.engine.registry import BUILTIN_PLUGINS, PluginError, load_registry
from tests.conftest import run_facegraph
from tests.support import REPO, make_plugin_dist

COMMAND_PLUGIN = """\
from facegraph.engine.cli.commands import Command
from facegraph.engine.hookspecs import hookimpl

def add_parser(sub):
    sub.add_parser("{name}", help="say hello").add_argument("who")

def run(args):
    print(f"hello {{args.who}}")
    return 0

@hookimpl
def facegraph_cli_commands():
    return [Command(add_parser, run)]
"""

TYPES_PLUGIN = """\
from facegraph.engine.hookspecs import hookimpl
from facegraph.engine.models import ModelSpec
from facegraph.engine.ports import PortType

MESH = PortType("{port}", "a triangle mesh")

@hookimpl
def facegraph_port_types():
    return [MESH]

@hookimpl
def facegraph_models():
    return [ModelSpec("tiny-mesh", "tiny.bin", "0" * 64, "tinypkg==1.0", "tiny/tiny.bin", "MIT", "a test model")]
"""


@pytest.fixture
def site(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    return tmp_path


def test_a_misspelt_hook_is_one_line_naming_the_plugin_and_the_hook(site):
    (site / "typo_plugin.py").write_text(
        "from facegraph.engine.hookspecs import hookimpl\n@hookimpl\ndef facegraph_node_type():\n    return []\n")
    with pytest.raises(PluginError) as info:
        load_registry(builtins=BUILTIN_PLUGINS + ("typo_plugin",), entry_points=False)
    message = str(info.value)
    assert message.startswith("plugin 'typo_plugin': 'facegraph_node_type' is not a facegraph hook; "
                              "did you mean 'facegraph_node_types'?") and "\n" not in message


def test_a_misspelt_hook_in_an_installed_plugin_stops_the_cli_with_one_line(tmp_path):
    (tmp_path / "typo2.py").write_text(
        "from facegraph.engine.hookspecs import hookimpl\n@hookimpl\ndef facegraph_cli_command():\n    return []\n")
    make_plugin_dist(tmp_path, "typo_pkg", "typo2", (tmp_path / "typo2.py").read_text(), "typo")
    done = run_facegraph("nodes", env={"PYTHONPATH": str(tmp_path)})
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert done.stderr.strip() == ("facegraph: plugin 'typo (typo_pkg)': 'facegraph_cli_command' is not a facegraph "
                                   "hook; did you mean 'facegraph_cli_commands'? (hooks: facegraph_cli_commands, "
                                   "facegraph_models, facegraph_node_types, facegraph_port_types, "
                                   "facegraph_regressors)")


def test_a_plugin_adds_a_cli_command_and_a_clash_names_both_plugins(tmp_path):
    make_plugin_dist(tmp_path, "hello_pkg", "fg_hello", COMMAND_PLUGIN.format(name="hello"), "hello")
    env = {"PYTHONPATH": str(tmp_path)}
    done = run_facegraph("hello", "world", env=env)
    assert (done.returncode, done.stdout) == (0, "hello world\n"), done.stderr
    assert "say hello" in run_facegraph("--help", env=env).stdout

    clash = tmp_path / "clash"
    clash.mkdir()
    make_plugin_dist(clash, "clash_pkg", "fg_clash", COMMAND_PLUGIN.format(name="rig"), "clash")
    done = run_facegraph("nodes", env={"PYTHONPATH": str(clash)})
    assert done.returncode == 1
    assert done.stderr.strip() == ("facegraph: command 'rig' is defined twice: by plugin "
                                   "'facegraph.plugins.training' and by plugin 'clash (clash_pkg)'")


def test_port_types_and_model_entries_come_from_hooks(site):
    make_plugin_dist(site, "mesh_pkg", "fg_mesh", TYPES_PLUGIN.format(port="TestMesh"), "mesh")
    registry = load_registry()
    assert str(port_type_named("TestMesh")) == "TestMesh"
    assert registry.models["tiny-mesh"].package == "tinypkg==1.0"
    assert models.spec("tiny-mesh").member == "tiny/tiny.bin"          # the store finds it by name
    assert "tiny-mesh" in models.catalogue() and MODEL_NAME in models.catalogue()


def test_a_port_type_clash_is_named(site):
    make_plugin_dist(site, "clash_types", "fg_clash_types", TYPES_PLUGIN.format(port="Weights"), "weights_again")
    with pytest.raises(PluginError, match="plugin 'weights_again \\(clash_types\\)': port type 'Weights' is "
                                          "already defined differently"):
        load_registry()


def test_facegraph_plugins_loads_only_the_named_entry_points(site, monkeypatch):
    make_plugin_dist(site, "mesh_pkg", "fg_mesh", TYPES_PLUGIN.format(port="TestMesh"), "mesh")
    make_plugin_dist(site, "clash_types", "fg_clash_types", TYPES_PLUGIN.format(port="Weights"), "weights_again")
    monkeypatch.setenv("FACEGRAPH_PLUGINS", "mesh")
    assert "tiny-mesh" in load_registry().models                      # the clashing one was not loaded
    monkeypatch.setenv("FACEGRAPH_PLUGINS", "nothing_by_that_name")
    assert list(load_registry().models) == [MODEL_NAME] and "source.sine" in load_registry().types   # built-ins always load


def test_facegraph_trace_hooks_prints_each_hook_call(tmp_path):
    done = run_facegraph("nodes", env={"FACEGRAPH_TRACE_HOOKS": "1"})
    assert done.returncode == 0
    lines = done.stderr.splitlines()
    assert "facegraph: hook facegraph_node_types of plugin 'facegraph.plugins.sources' -> [<class " in done.stderr
    assert any(line.startswith("facegraph: hook facegraph_cli_commands of plugin 'facegraph.plugins.training' -> "
                               "[Command(") for line in lines)
    assert "facegraph_node_types" not in run_facegraph("nodes").stderr


def tracked_engine_modules():
    listed = subprocess.run(["git", "ls-files", "engine/*.py"], cwd=REPO, capture_output=True, text=True)
    return [REPO / name for name in listed.stdout.split()]


# The engine is face- and protocol-neutral: the face domain (facegraph.values, plugins/face) and the
# wire protocols (ZeroMQ, OSC, msgpack, WebSocket) and images (OpenCV) belong to the families.
NOT_FOR_THE_ENGINE = ("facegraph.plugins", "facegraph.values", "zmq", "pythonosc", "msgpack", "websockets", "cv2")


def test_engine_imports_nothing_face_or_protocol_specific():
    offenders = []
    for path in tracked_engine_modules():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else [])
            offenders += [f"{path.relative_to(REPO)}:{node.lineno} imports {n}" for n in names
                          if any(n == banned or n.startswith(banned + ".") for banned in NOT_FOR_THE_ENGINE)]
    assert len(tracked_engine_modules()) > 20
    assert not offenders, ("engine/ must not import plugins/, values/ or a protocol library; a command that needs "
                           f"plugin code is that plugin's facegraph_cli_commands hook: {offenders}")