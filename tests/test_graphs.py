"""Every graph shipped in graphs/ validates (CI runs this on a clean checkout)."""

import pytest

from facegraph.engine import load_graph
from tests.support import REPO

GRAPHS = sorted((REPO / "graphs").rglob("*.yaml"))
GRAPHS = [g for g in GRAPHS if "rigs" not in g.parts]


@pytest.mark.parametrize("path", GRAPHS, ids=[g.name for g in GRAPHS])
def test_graph_validates(path):
    load_graph(path)


def test_demo_graph_runs(tmp_path):
    demo = REPO / "graphs" / "demo.yaml"
    out = tmp_path / "demo.jsonl"
    result = load_graph(demo, [f"out.path={out}"]).run()
    assert result.exit_code == 0
    assert len(out.read_text().splitlines()) == 90
