"""Blender: takes keyed into .blend files (sink.blender) and a live add-on (live_addon.py, `facegraph blender addon`).

Blender's Python (bpy) pins numpy below 2, which the core's OpenCV and LiteRT cannot share, so bpy
never loads into a graph's process: runtime.py finds a Blender (FACEGRAPH_BLENDER: a `blender`
executable or a Python with the bpy module; else `blender` on PATH) and runs a script in it
(keyframes_worker.py, standard library + bpy + numpy only). docs/blender.md.
"""

from facegraph.engine.hookspecs import hookimpl, imported


@hookimpl
def facegraph_node_types():
    """This family's node types."""
    return imported("facegraph.plugins.blender.sink_blender:BlenderSink")


@hookimpl
def facegraph_cli_commands():
    """This family's `facegraph` subcommands."""
    return imported("facegraph.plugins.blender.addon_command:COMMAND")
