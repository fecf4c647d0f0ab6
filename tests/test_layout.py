"""The test tree's rules: no test module imports another (shared helpers live in conftest.py, tests/support.py,
tests/fakes/ and the *_support / *_helpers modules)."""

import ast
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def test_no_test_module_imports_another_test_module():
    offenders = []
    for path in TESTS.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                module = node.module or ""
            elif isinstance(node, ast.Import):
                module = " ".join(a.name for a in node.names)
            else:
                continue
            if any(part.startswith("test_") for name in module.split() for part in name.split(".")):
                offenders.append(f"{path.relative_to(TESTS)}:{node.lineno} imports {'.' * getattr(node, 'level', 0)}{module}")
    assert not offenders, offenders
