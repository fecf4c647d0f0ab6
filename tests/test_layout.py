"""The test tree's rules: no test module imports another, and helpers shared by several test modules live in one
place: tests/support/ (tests.support and its modules: face, filters, mappers, zmq, ...), the fake peers in
tests/fakes/, fixtures in conftest.py files. Nothing else under tests/ is imported by another file."""

import ast
from pathlib import Path

from tests.support import REPO

TESTS = REPO / "tests"
SHARED = ("tests.support", "tests.fakes")   # packages any file under tests/ may import from


def imported_modules(path: Path):
    """(line, module) of each import in `path`, relative imports resolved against the file's package;
    `from package import name` also yields package.name (it may be a module)."""
    package = list(path.relative_to(REPO).with_suffix("").parts)[:-1]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            module = ".".join([*base, *([node.module] if node.module else [])])
            yield node.lineno, module
            for alias in node.names:
                yield node.lineno, f"{module}.{alias.name}"


def test_no_test_module_imports_another_test_module():
    offenders = []
    for path in TESTS.rglob("*.py"):
        for line, module in imported_modules(path):
            if any(part.startswith("test_") for part in module.split(".")):
                offenders.append(f"{path.relative_to(TESTS)}:{line} imports {module}")
    assert not offenders, offenders


def test_only_support_fakes_and_conftest_are_imported_by_other_test_files():
    """A helper another file needs moves to tests/support/ (or tests/fakes/ for a fake peer, a conftest.py for a
    fixture): a test module, or a helper module beside the tests, is never imported."""
    local = {".".join(p.relative_to(REPO).with_suffix("").parts).removesuffix(".__init__")
             for p in TESTS.rglob("*.py")}
    offenders = []
    for path in TESTS.rglob("*.py"):
        for line, module in imported_modules(path):
            if module not in local or module == "tests" or module.endswith(".conftest"):
                continue   # not a file under tests/ (`from tests.support import REPO` also yields tests.support.REPO)
            if not any(module == shared or module.startswith(f"{shared}.") for shared in SHARED):
                offenders.append(f"{path.relative_to(TESTS)}:{line} imports {module}")
    assert not offenders, offenders


def test_no_helper_module_outside_support_and_fakes():
    """Beside the tests only test_*.py files, conftest.py and packages' __init__.py (a child-process script run by a
    test's file path, such as hostile/probe_file_fields.py, is named in `allowed`)."""
    allowed = {"hostile/probe_file_fields.py"}   # test_file_fields.py runs it as a script, never imports it
    others = []
    for path in TESTS.rglob("*.py"):
        relative = path.relative_to(TESTS)
        if relative.parts[0] in ("support", "fakes", "data") or str(relative) in allowed:
            continue
        if not (path.name.startswith("test_") or path.name in ("conftest.py", "__init__.py")):
            others.append(str(relative))
    assert not others, f"helpers belong in tests/support/ or tests/fakes/: {others}"
