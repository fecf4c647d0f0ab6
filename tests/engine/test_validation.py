"""Every user mistake in a graph file gives one clear line: file, node, field, expected/found, hint."""

import pytest

SINE_TO_NULL = """\
version: 1
nodes:
  - id: sine
    type: source.sine
    config: {count: 3}
  - id: out
    type: sink.null
    inputs: {in: sine.weights}
"""


def check_error(cli, path, *fragments):
    code, out, err = cli("validate", path)
    assert code == 1
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in err, f"{fragment!r} not in {err!r}"
    return err


def test_valid_graph_passes(cli, write_graph):
    path = write_graph(SINE_TO_NULL)
    code, out, err = cli("validate", path)
    assert code == 0, err
    assert f"{path}: ok" in out


def test_yaml_syntax_error_names_line(cli, write_graph):
    path = write_graph("version: 1\nnodes:\n  - id: a\n    type: [source.sine\n")
    check_error(cli, path, f"{path}:", "YAML syntax error")
    err = cli("validate", path)[2]
    assert f"{path}:5:" in err or f"{path}:4:" in err


def test_unknown_node_type_suggests_nearest(cli, write_graph):
    path = write_graph(SINE_TO_NULL.replace("type: sink.null", "type: sink.nul"))
    check_error(cli, path, str(path), "node 'out'", "unknown node type 'sink.nul'", "did you mean 'sink.null'")


def test_duplicate_id(cli, write_graph):
    path = write_graph(SINE_TO_NULL + "  - id: out\n    type: sink.null\n    inputs: {in: sine.weights}\n")
    check_error(cli, path, "duplicate node id 'out'")


def test_unknown_input_port(cli, write_graph):
    path = write_graph(SINE_TO_NULL.replace("inputs: {in: sine.weights}", "inputs: {inn: sine.weights}"))
    check_error(cli, path, "node 'out'", "input 'inn'", "did you mean 'in'", "(it has: in)")


def test_missing_input_port(cli, write_graph):
    path = write_graph(SINE_TO_NULL.replace("    inputs: {in: sine.weights}\n", ""))
    check_error(cli, path, "node 'out'", "input 'in': not connected")


def test_reference_to_missing_node(cli, write_graph):
    path = write_graph(SINE_TO_NULL.replace("in: sine.weights", "in: sin.weights"))
    check_error(cli, path, "node 'out'", "no node 'sin'", "did you mean 'sine'")


def test_reference_to_missing_output(cli, write_graph):
    path = write_graph(SINE_TO_NULL.replace("in: sine.weights", "in: sine.weight"))
    check_error(cli, path, "node 'out' input 'in': no output 'sine.weight'; did you mean 'weights'?",
                "'sine' (source.sine) has: weights")


def test_port_type_mismatch(cli, write_graph, monkeypatch):
    from facegraph.engine.ports import FRAME
    from facegraph.plugins.sinks.null import NullSink
    from facegraph.engine.node import Input

    monkeypatch.setattr(NullSink, "inputs", {"in": Input(FRAME)})
    path = write_graph(SINE_TO_NULL)
    check_error(cli, path, "node 'out'", "type mismatch: expected Frame, found Weights from 'sine.weights'")


def test_pass_through_output_takes_input_type(cli, write_graph, monkeypatch):
    from facegraph.engine.node import Input
    from facegraph.engine.ports import FRAME
    from facegraph.plugins.sinks.null import NullSink

    monkeypatch.setattr(NullSink, "inputs", {"in": Input(FRAME)})
    path = write_graph("""\
        version: 1
        nodes:
          - {id: sine, type: source.sine}
          - {id: d, type: util.delay, inputs: {in: sine.weights}}
          - {id: out, type: sink.null, inputs: {in: d.out}}
        """)
    check_error(cli, path, "expected Frame, found Weights from 'd.out' (util.delay)")


def test_cycle(cli, write_graph):
    path = write_graph("""\
        version: 1
        nodes:
          - {id: a, type: util.delay, inputs: {in: b.out}}
          - {id: b, type: util.delay, inputs: {in: a.out}}
          - {id: out, type: sink.null, inputs: {in: b.out}}
        """)
    check_error(cli, path, "cycle in the graph", "a -> b -> a")


@pytest.mark.parametrize("config, message", [
    pytest.param("{count: 3, frq: 2}", "config 'frq': unknown key; did you mean 'freq'?", id="unknown_key"),
    pytest.param("{count: three}", "config 'count': expected int, found str 'three'", id="wrong_type"),
    pytest.param("{count: 3, fps: -5}", "config 'fps': expected a value >= 0, found -5", id="out_of_range"),
])
def test_config_mistakes_name_the_node_and_field(cli, write_graph, config, message):
    path = write_graph(SINE_TO_NULL.replace("{count: 3}", config))
    check_error(cli, path, "node 'sine'", message)


def test_bad_mode_and_unknown_top_level_key(cli, write_graph):
    path = write_graph(SINE_TO_NULL.replace("version: 1", "version: 1\nmode: realtime\nnode: []"))
    err = check_error(cli, path, "'mode': expected live or offline, found 'realtime'", "unknown top-level key 'node'")
    assert len(err.strip().splitlines()) == 2  # every mistake reported, one line each


def test_bad_input_reference_shape(cli, write_graph):
    path = write_graph(SINE_TO_NULL.replace("in: sine.weights", "in: sine"))
    check_error(cli, path, "input 'in': expected 'node_id.output_port', found 'sine'")


def test_input_policy_is_checked(cli, write_graph):
    path = write_graph(SINE_TO_NULL.replace("in: sine.weights", "in: {from: sine.weights, policy: newest}"))
    check_error(cli, path, "input 'in' 'policy': expected latest or block, found 'newest'")


def test_missing_graph_file(cli, tmp_path):
    check_error(cli, tmp_path / "nope.yaml", "nope.yaml: no such graph file")


def test_not_a_mapping(cli, write_graph):
    check_error(cli, write_graph("- just\n- a list\n"), "expected a mapping with 'version' and 'nodes'")


@pytest.mark.parametrize("override, fragment", [
    ("sine.count=many", "config 'count': expected int, found str 'many'"),
    ("sine.fps=-1", "config 'fps': expected a value >= 0"),
    ("sin.count=3", "no node 'sin'; did you mean 'sine'?"),
    ("sine=3", "expected node_id.key=value"),
])
def test_set_overrides_are_validated(cli, write_graph, override, fragment):
    code, out, err = cli("validate", write_graph(SINE_TO_NULL), "--set", override)
    assert code == 1 and fragment in err and "Traceback" not in err


def test_set_override_changes_config(write_graph):
    from facegraph.engine import load_graph

    graph = load_graph(write_graph(SINE_TO_NULL), ["sine.count=7", "sine.names=[x, y]", "sine.freq=2"])
    config = graph.nodes["sine"].config
    assert config.count == 7 and config.names == ["x", "y"] and config.freq == 2.0
