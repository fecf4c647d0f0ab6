"""What may import what: no import circles among facegraph's modules, and no family borrowing the shared
maths from another family (it lives in values/). docs/architecture.md draws the layers."""

import ast
import subprocess
from pathlib import Path

from tests.support import REPO

PACKAGES = {"engine": "facegraph.engine", "values": "facegraph.values", "plugins": "facegraph.plugins"}


def module_files() -> dict[str, Path]:
    listed = subprocess.run(["git", "ls-files", *(f"{folder}/*.py" for folder in PACKAGES)], cwd=REPO,
                            capture_output=True, text=True, check=True).stdout.split()
    modules = {}
    for name in listed:
        path = REPO / name
        parts = list(path.relative_to(REPO).with_suffix("").parts)
        parts[0] = PACKAGES[parts[0]]
        if parts[-1] == "__init__":
            parts.pop()
        modules[".".join(parts)] = path
    return modules


def imports_of(path: Path, known: dict[str, Path]) -> set[str]:
    """The facegraph modules a file imports, at the top or inside functions; `if TYPE_CHECKING:` blocks are
    annotations, not imports, and are skipped."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skipped = {id(n) for block in ast.walk(tree) if isinstance(block, ast.If)
               and getattr(block.test, "id", getattr(block.test, "attr", "")) == "TYPE_CHECKING"
               for n in ast.walk(block)}
    found = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("facegraph"):
            for alias in node.names:   # `from pkg import module` imports the module
                name = f"{node.module}.{alias.name}"
                found.add(name if name in known else node.module)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("facegraph")}
    return found & set(known)


def test_no_module_imports_back_up_a_circle():
    known = module_files()
    graph = {name: imports_of(path, known) - {name} for name, path in known.items()}
    cycles, state = [], {}

    def visit(node, trail):
        state[node] = "open"
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                cycles.append(" -> ".join(trail[trail.index(nxt):] + [nxt]) if nxt in trail else nxt)
            elif nxt not in state:
                visit(nxt, trail + [nxt])
        state[node] = "done"

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    assert len(known) > 150
    assert not cycles, f"import circles (move the shared part below both): {cycles}"


def test_values_imports_only_the_engine():
    known = module_files()
    offenders = [f"{name} imports {target}" for name, path in known.items() if name.startswith("facegraph.values")
                 for target in imports_of(path, known) if target.startswith("facegraph.plugins")]
    assert not offenders, offenders
