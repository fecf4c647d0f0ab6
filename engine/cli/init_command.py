"""`facegraph init DIR`: the shipped sample graphs, media and rigs copied into DIR/graphs, and DIR/out for their
outputs (for pip installs: every README command then works in DIR)."""

from __future__ import annotations

import argparse
from pathlib import Path

from facegraph.engine.cli.commands import Command
from facegraph.engine.errors import FacegraphError


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the `init` subcommand on the main parser's subparsers."""
    parser = sub.add_parser("init", help="copy the sample graphs, media and rigs into DIR/graphs (run them from DIR)")
    parser.add_argument("dir", metavar="DIR", nargs="?", default=".", help="folder to set up (default: here)")


def run(args: argparse.Namespace) -> int:
    """Copy what is missing, keep what is there, and say how to run a graph."""
    from facegraph.engine.samples import copy_samples, shipped_graphs

    dest = Path(args.dir)
    if dest.exists() and not dest.is_dir():
        raise FacegraphError(f"init {dest}: not a folder")
    try:
        copied, kept = copy_samples(dest)
        (dest / "out").mkdir(exist_ok=True)   # where the sample graphs write (make demo makes it too)
    except OSError as exc:
        raise FacegraphError(f"init {dest}: cannot write {exc.filename or dest}: {exc.strerror or exc}") from None
    print(f"{dest / 'graphs'}: {len(copied)} files copied" + (f", {len(kept)} already there (kept)" if kept else ""))
    print(f"graphs: {', '.join(shipped_graphs())}")
    where = "" if dest.resolve() == Path.cwd().resolve() else f"cd {dest} && "
    print(f"next: {where}facegraph run graphs/image_to_expression.yaml --stats")
    return 0


COMMAND = Command(add_parser, run)
