"""Plugin registration: built-ins and entry points through one hook, duplicates and failures named."""

import pytest

from facegraph.engine.registry import BUILTIN_PLUGINS, PluginError, load_registry
from tests.conftest import run_facegraph
from tests.support import make_plugin_dist

GOOD_PLUGIN = """\
from facegraph.engine import Input, Node, Output
from facegraph.engine.hookspecs import hookimpl

class Double(Node):
    \"\"\"Doubles a number.\"\"\"
    type_name = "extra.double"
    inputs = {"in": Input()}
    outputs = {"out": Output()}
    def process(self, packets):
        return packets["in"].value * 2

@hookimpl
def facegraph_node_types():
    return [Double]
"""


def test_builtins_register_through_the_hook():
    registry = load_registry(entry_points=False)
    assert set(registry.types) >= {"source.sine", "util.delay", "sink.jsonl", "sink.null"}
    assert registry.origin["source.sine"] == "facegraph.plugins.sources"


def test_duplicate_type_name_names_both_plugins(tmp_path, monkeypatch):
    (tmp_path / "dupe_plugin.py").write_text(GOOD_PLUGIN.replace("extra.double", "source.sine"))
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(PluginError) as info:
        load_registry(builtins=BUILTIN_PLUGINS + ("dupe_plugin",), entry_points=False)
    assert "'source.sine' is defined twice" in str(info.value)
    assert "facegraph.plugins.sources" in str(info.value) and "dupe_plugin" in str(info.value)


def test_hook_returning_a_non_node_is_named(tmp_path, monkeypatch):
    (tmp_path / "bad_hook.py").write_text(
        "from facegraph.engine.hookspecs import hookimpl\n@hookimpl\ndef facegraph_node_types():\n    return [42]\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(PluginError, match="plugin 'bad_hook'.*returned 42"):
        load_registry(builtins=BUILTIN_PLUGINS + ("bad_hook",), entry_points=False)


def test_external_plugin_via_entry_point_runs_in_a_graph(tmp_path, write_graph):
    make_plugin_dist(tmp_path, "facegraph_extra", "fg_extra", GOOD_PLUGIN, "extra")
    env = {"PYTHONPATH": str(tmp_path)}
    listed = run_facegraph("nodes", env=env)
    assert listed.returncode == 0 and "extra.double" in listed.stdout and "Doubles a number." in listed.stdout
    graph = write_graph("""\
        version: 1
        nodes:
          - {id: src, type: source.sine, config: {fps: 0, count: 2, names: [x]}}
          - {id: d, type: util.delay, inputs: {in: src.weights}}
          - {id: out, type: sink.jsonl, inputs: {in: d.out}}
        """)
    assert run_facegraph("validate", graph, env=env).returncode == 0
    described = run_facegraph("describe", "extra.double", env=env)
    assert "plugin: extra (facegraph_extra)" in described.stdout


def test_plugin_that_fails_to_import_is_reported_by_name(tmp_path, write_graph):
    make_plugin_dist(tmp_path, "broken_pkg", "fg_broken", "import no_such_module_here\n", "broken")
    env = {"PYTHONPATH": str(tmp_path)}
    listed = run_facegraph("nodes", env=env)
    assert listed.returncode == 0  # the rest still works
    assert "plugin 'broken' (package broken_pkg) failed to load: ModuleNotFoundError" in listed.stderr
    graph = write_graph("""\
        version: 1
        nodes:
          - {id: src, type: broken.thing}
        """)
    checked = run_facegraph("validate", graph, env=env)
    assert checked.returncode == 1
    assert "unknown node type 'broken.thing'" in checked.stderr and "plugin 'broken'" in checked.stderr
    assert "Traceback" not in checked.stderr
