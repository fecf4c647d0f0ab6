"""`facegraph` subcommands come from plugins: a `facegraph_cli_commands` hook returns `Command`s.

A command module defines `add_parser(subparsers)` (it calls `subparsers.add_parser(name, ...)`
and adds its arguments) and `run(args) -> exit code`, and ends with
`COMMAND = Command(add_parser, run)`; its family's `__init__.py` returns it::

    @hookimpl
    def facegraph_cli_commands():
        from mypkg.hello_command import COMMAND
        return [COMMAND]

Built-in families (`BUILTIN_PLUGINS`, engine/registry.py) are registered through the same path
as a third-party plugin. Heavy imports belong inside `run`: every command's module is imported
to build the parser.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass

import pluggy

from facegraph.engine.registry import PluginError, hook_results


@dataclass(frozen=True)
class Command:
    """One subcommand: `add_parser(subparsers)` registers it, `run(args)` runs it (FacegraphError -> one line)."""

    add_parser: Callable[[argparse._SubParsersAction], None]
    run: Callable[[argparse.Namespace], int]


def add_commands(sub: argparse._SubParsersAction, pm: pluggy.PluginManager) -> None:
    """Register every plugin's commands on `sub`; each parser gets `run_command` (args.run_command(args)).

    A name defined twice stops start-up naming both plugins, as a duplicate node type does.
    """
    origin = dict.fromkeys(sub.choices, "facegraph")
    for plugin, commands in hook_results(pm.hook.facegraph_cli_commands):
        for command in commands:
            if not isinstance(command, Command):
                raise PluginError(f"plugin '{plugin}': facegraph_cli_commands returned {command!r}, "
                                  "expected Command(add_parser, run)")
            before = set(sub.choices)
            try:
                command.add_parser(sub)
            except argparse.ArgumentError as exc:   # argparse: "conflicting subparser: NAME"
                name = str(exc).rsplit(": ", 1)[-1]
                raise PluginError(f"command '{name}' is defined twice: by plugin '{origin.get(name, '?')}' "
                                  f"and by plugin '{plugin}'") from None
            added = set(sub.choices) - before
            if not added:
                raise PluginError(f"plugin '{plugin}': a Command's add_parser registered no subcommand")
            for name in added:
                sub.choices[name].set_defaults(run_command=command.run)
                origin[name] = plugin
