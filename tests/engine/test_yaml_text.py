"""Graph and rig YAML: duplicate keys, base-60 numbers, huge numbers and deep nesting are one-line errors."""

from __future__ import annotations

import pytest

from facegraph.engine import GraphError, load_graph
from facegraph.engine.errors import FacegraphError
from facegraph.engine.spec import parse_spec
from facegraph.engine.yaml_text import load_yaml, scalar

GRAPH = """version: 1
nodes:
  - id: sine
    type: source.sine
    config: {names: [a], fps: 0, count: 5}
  - id: out
    type: sink.jsonl
    inputs: {in: sine.weights}
    config: {path: out.jsonl}
"""


def test_yaml_1_2_numbers_and_the_dash():
    assert scalar("12:30") == "12:30" and load_yaml("t: 1:20:00") == {"t": "1:20:00"}   # YAML 1.1: 750, 4800
    assert scalar("12") == 12 and scalar("0.5") == 0.5 and scalar("1e3") == 1000.0 and scalar("-") == "-"
    assert scalar("[a, b]") == ["a", "b"] and scalar("true") is True and scalar("") == ""


def test_a_duplicate_key_in_a_graph_is_an_error_with_its_line(tmp_path):
    text = GRAPH.replace("config: {names: [a], fps: 0, count: 5}", "config: {names: [a], fps: 0, count: 5, fps: 3}")
    with pytest.raises(GraphError, match=r"g.yaml:5:.*duplicate key 'fps'"):
        parse_spec(text, "g.yaml")
    twice = GRAPH + "version: 1\n"
    with pytest.raises(GraphError, match="duplicate key 'version'"):
        parse_spec(twice, "g.yaml")


def test_a_base_60_override_is_refused_not_read_as_750(tmp_path):
    path = tmp_path / "g.yaml"
    path.write_text(GRAPH)
    with pytest.raises(GraphError, match="'count'.*12:30"):
        load_graph(path, ["sine.count=12:30"])
    graph = load_graph(path, ["out.path=-"])                         # the Python API's example: stdout
    assert graph.nodes["out"].config.path == "-"


@pytest.mark.parametrize("value", ["9" * 5000, "[" * 20000 + "]" * 20000])
def test_a_huge_number_or_deep_nesting_is_one_line(value):
    with pytest.raises(GraphError, match="YAML"):
        parse_spec(GRAPH.replace("count: 5", f"count: {value}"), "g.yaml")


def test_a_rig_file_with_a_duplicate_key_is_refused(tmp_path):
    from facegraph.plugins.rigs.rig import load_rig

    (tmp_path / "rig.yaml").write_text("name: r\nname: s\nblendshapes: [a]\n"
                                       "geometry: {format: obj, neutral: n.obj, shapes: '{name}.obj'}\n")
    with pytest.raises(FacegraphError, match="rig.yaml: line 2 not valid YAML: duplicate key 'name'"):
        load_rig(tmp_path / "rig.yaml")


def test_a_billion_laughs_config_value_is_described_in_bounded_memory():
    """YAML aliases 9 deep nest 9^9 items in a few lines; the error message must not expand them."""
    import tracemalloc

    from facegraph.engine import build_graph
    from facegraph.engine.errors import GraphErrors

    lines = ["a: &a [x, x, x, x, x, x, x, x, x]"]
    for i in range(7):                       # 9^8 leaves: a full repr() would be ~1.7 GB of text
        parent, child = chr(97 + i), chr(98 + i)
        lines.append(f"{child}: &{child} [" + ", ".join([f"*{parent}"] * 9) + "]")
    doc = ("version: 1\nnodes:\n  - id: s\n    type: source.sine\n    config:\n      fps: 0\n      names:\n"
           + "".join(f"        {line}\n" for line in lines))
    tracemalloc.start()
    try:
        with pytest.raises((GraphError, GraphErrors), match="'names': expected list of str, found map"):
            build_graph(parse_spec(doc, "laughs.yaml"))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 50 * 1024 * 1024


def test_a_set_value_with_a_hash_is_taken_as_typed_never_cut_at_a_comment():
    from facegraph.engine.yaml_text import scalar

    assert scalar("take #2.mp4") == "take #2.mp4"            # YAML alone would read 'take'
    assert scalar("  # all comment") == "  # all comment"
    assert scalar('"quoted #1"') == "quoted #1"              # quoted: YAML keeps it, so does --set
    assert scalar("a#b") == "a#b" and scalar("12") == 12 and scalar("[1, 2]") == [1, 2]
