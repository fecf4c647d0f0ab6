"""The package layout that pyproject declares matches the folders on disk."""

import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_listed_in_pyproject():
    config = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    on_disk = set()
    for prefix, folder in config["package-dir"].items():
        for init in (REPO / folder).rglob("__init__.py"):
            relative = init.parent.relative_to(REPO / folder)
            on_disk.add(".".join([prefix, *relative.parts]))
    assert on_disk == listed


def test_builtin_plugin_modules_exist():
    from facegraph.engine.registry import BUILTIN_PLUGINS
    import importlib

    for name in BUILTIN_PLUGINS:
        module = importlib.import_module(name)
        assert hasattr(module, "facegraph_node_types") or hasattr(module, "facegraph_regressors"), name
