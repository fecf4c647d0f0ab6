"""The `facegraph` command: run, validate, nodes, describe here; every other subcommand from a plugin hook."""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from importlib import metadata

from facegraph.engine.cli.commands import add_commands
from facegraph.engine.errors import FacegraphError, GraphError, GraphErrors
from facegraph.engine.graph import load_graph
from facegraph.engine.registry import BUILTIN_PLUGINS, load_registry, plugin_manager

log = logging.getLogger("facegraph")


def _version() -> str:
    """The installed package's version (pyproject.toml), or 'unknown' when run from a bare checkout."""
    try:
        return metadata.version("facegraph")
    except metadata.PackageNotFoundError:
        return "unknown"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="facegraph", description="Face -> character animation dataflow engine")
    parser.add_argument("--debug", action="store_true", help="show tracebacks and debug logs")
    parser.add_argument("--version", action="version", version=f"facegraph {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser("run", help="run a graph")
    run.add_argument("graph", help="graph YAML file")
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="NODE.KEY=VALUE",
                     help="override a node's config value (repeatable)")
    run.add_argument("--mode", choices=("live", "offline"), help="override the graph's mode")
    run.add_argument("--stats", action="store_true", help="print a stats table at exit (stderr)")
    run.add_argument("--stats-json", metavar="FILE", help="write the stats as JSON to FILE")
    run.add_argument("--quiet", action="store_true",
                     help="no progress line (shown for videos, images and counted sources: frames done/total, fps, ETA)")

    validate = sub.add_parser("validate", help="check graph files without running them")
    validate.add_argument("graphs", nargs="+", metavar="GRAPH")
    validate.add_argument("--set", dest="overrides", action="append", default=[], metavar="NODE.KEY=VALUE")

    sub.add_parser("nodes", help="list node types")
    describe = sub.add_parser("describe", help="show a node type's ports and config")
    describe.add_argument("type", metavar="TYPE")
    for name, run_command in (("run", _cmd_run), ("validate", _cmd_validate), ("nodes", _cmd_nodes),
                              ("describe", _cmd_describe)):
        sub.choices[name].set_defaults(run_command=run_command)
    add_commands(sub, plugin_manager(BUILTIN_PLUGINS)[0])
    return parser


def _cmd_run(args) -> int:
    graph = load_graph(args.graph, args.overrides, mode=args.mode)
    stats_file = _open_stats_json(args.stats_json) if args.stats_json else None   # before the run, not after
    result = graph.run(handle_signals=True, progress=not args.quiet)
    if args.stats:
        print(result.stats.table(), file=sys.stderr)
    if stats_file is not None:
        data = result.stats.to_dict() | {"exit_code": result.exit_code}
        with stats_file:
            stats_file.write(json.dumps(data, indent=2) + "\n")
    if result.message:
        print(f"facegraph: {result.message}", file=sys.stderr)
    return result.exit_code


def _open_stats_json(path: str):
    """The --stats-json file, opened for writing; FacegraphError naming it when it cannot be."""
    try:
        return open(path, "w", encoding="utf-8")
    except OSError as exc:
        raise FacegraphError(f"--stats-json {path}: cannot write: {exc.strerror or exc}") from None


def _cmd_validate(args) -> int:
    failed = 0
    for path in args.graphs:
        try:
            load_graph(path, args.overrides)
        except FacegraphError as exc:
            print(str(exc), file=sys.stderr)
            failed += 1
        else:
            print(f"{path}: ok")
    return 1 if failed else 0


def _cmd_nodes(_args) -> int:
    registry = load_registry()
    width = max(len(name) for name in registry.types)
    for name in sorted(registry.types):
        print(f"{name:<{width}}  {registry.types[name].description()}")
    for failed in registry.failed:
        print(f"facegraph: plugin '{failed.name}' (package {failed.package}) failed to load: {failed.reason}",
              file=sys.stderr)
    return 0


def _cmd_describe(args) -> int:
    registry = load_registry()
    cls = registry.get(args.type)
    if cls is None:
        print(f"facegraph: {registry.unknown_type_message(args.type)}", file=sys.stderr)
        return 1
    print(f"{cls.type_name} — {cls.description()}  (plugin: {registry.origin[cls.type_name]})")
    print("inputs:" if cls.inputs else "inputs: none")
    for name, port in cls.inputs.items():
        flags = ", side input" if port.side else (", optional" if port.optional else "")
        print(f"  {name:<14} {str(port.type):<12} {port.doc}{flags}")
    print("outputs:" if cls.outputs else "outputs: none")
    for name, port in cls.outputs.items():
        print(f"  {name:<14} {str(port.type):<12} {port.doc}")
    print("config:" if cls.config_schema.fields else "config: none")
    for name, field in cls.config_schema.fields.items():
        default = "required" if field.required else f"default {json.dumps(field.default)}"
        print(f"  {name:<14} {field.type_label():<12} {default:<20} {field.doc}{_bounds(field)}")
    return 0


def _bounds(field) -> str:
    """What validation enforces beyond the type, so a user can see it without the source."""
    parts = [f"{label} {value}" for label, value in (("min", field.min), ("max", field.max)) if value is not None]
    if field.choices:
        parts.append("one of " + ", ".join(json.dumps(c) for c in field.choices))
    return f" [{'; '.join(parts)}]" if parts else ""


def main(argv: list[str] | None = None) -> int:
    """Entry point; every user mistake ends as one line on stderr and exit status 1."""
    try:
        parser = _parser()   # loads the command plugins: a broken one is one line, not a traceback
    except FacegraphError as exc:
        print(f"facegraph: {exc}", file=sys.stderr)
        return 1
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.debug else logging.INFO,
                        format="facegraph: %(message)s", stream=sys.stderr)
    try:
        return args.run_command(args)
    except FacegraphError as exc:
        if args.debug:
            raise
        # graph errors already start with the file name; others get the program's name
        print(exc if isinstance(exc, (GraphError, GraphErrors)) else f"facegraph: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # the reader went away (`facegraph describe X | head`): not an error of ours; stop writing
        # to the closed pipe, so the interpreter's final flush does not raise again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
