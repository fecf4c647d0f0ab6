"""examplerig.fox: MediaPipe/ARKit blendshapes -> the fox character's shapes, with the mapping shipped in the package."""

from pathlib import Path

from facegraph.engine import Field, Schema
from facegraph.engine.hookspecs import hookimpl
from facegraph.plugins.mappers.linear import LinearMapper

MAPPER = Path(__file__).with_name("fox_mapper.json")


class FoxMapper(LinearMapper):
    """The fox character: maps MediaPipe blendshapes to its mouth, ear and eye shapes."""

    type_name = "examplerig.fox"
    config_schema = LinearMapper.config_schema | Schema(
        path=Field(str, str(MAPPER), "mapping file (default: the one shipped with this package)"))


@hookimpl
def facegraph_node_types():
    return [FoxMapper]
