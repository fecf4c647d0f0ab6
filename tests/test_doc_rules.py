"""Rules the docs keep: every hook the engine specifies is on the plugins page and the page names no hook that
is gone (as datasette checks its plugin hooks against its docs); no page cites a path of one machine, nor a
file of this repository that is not there (a module moved, a test renamed)."""

import re

from facegraph.engine import hookspecs
from tests.support import REPO

PLUGINS_PAGE = REPO / "docs" / "plugins.md"
# a home folder, a checkout or virtualenv on someone's disk: what a reader's machine does not have
MACHINE_PATH = re.compile(r"(/home/\w|/Users/\w|/root/|/work/|[A-Z]:\\Users|site-packages/|\.venv/lib/)")


def test_every_hookspec_is_documented_and_every_documented_hook_exists():
    specs = {name for name in dir(hookspecs) if name.startswith("facegraph_")}
    table = set(re.findall(r"^\| `(facegraph_\w+)` \|", PLUGINS_PAGE.read_text(encoding="utf-8"), re.M))
    assert len(specs) >= 5
    assert specs - table == set(), f"hooks missing from docs/plugins.md's hook table: {sorted(specs - table)}"
    assert table - specs == set(), f"docs/plugins.md documents hooks that do not exist: {sorted(table - specs)}"


def test_each_hook_names_what_it_returns_on_the_page():
    text = PLUGINS_PAGE.read_text(encoding="utf-8")
    for name in (n for n in dir(hookspecs) if n.startswith("facegraph_")):
        row = next(line for line in text.splitlines() if line.startswith(f"| `{name}` |"))
        returns = row.split("|")[2].strip()
        assert returns, f"docs/plugins.md: the row of {name} says nothing of what it returns"


def test_no_page_cites_a_path_of_one_machine():
    found = [f"{page.relative_to(REPO)}:{number}: {line.strip()[:100]}"
             for page in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
             for number, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1)
             if MACHINE_PATH.search(line)]
    assert not found, found


REPO_PATH = re.compile(r"(?<![\w/.~-])((?:tests|plugins|engine|values|graphs|benchmarks|docs)/[\w./-]+\.(?:py|yaml|md|json|onnx|gltf))")


def test_every_repository_file_a_page_names_exists():
    missing = [f"{page.relative_to(REPO)}:{number}: {path}"
               for page in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
               for number, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1)
               for path in REPO_PATH.findall(line)
               if "..." not in path and not (REPO / path).exists()]
    assert not missing, missing
