"""The package layout that pyproject declares matches the folders on disk."""

import tomllib

from tests.support import REPO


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
        assert any(hasattr(module, hook) for hook in ("facegraph_node_types", "facegraph_regressors",
                                                       "facegraph_cli_commands", "facegraph_port_types")), name


def test_the_preview_static_files_are_package_data():
    """Every file of the preview page and the vendored three.js is matched by a package-data glob
    (a wheel built from pyproject.toml ships them; checked once with `pip wheel .`)."""
    config = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    package = REPO / "plugins" / "preview"
    covered = {p for pattern in config["package-data"]["facegraph.plugins.preview"] for p in package.glob(pattern)
               if p.is_file()}
    files = {p for p in (package / "static").rglob("*") if p.is_file()}
    assert files and files == covered, sorted(str(p.relative_to(package)) for p in files - covered)
    assert (package / "static" / "three" / "LICENSE").read_text().startswith("The MIT License")
