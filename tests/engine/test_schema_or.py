"""Schema | Schema: how node schemas are composed (the mappers' face and control fields)."""

from facegraph.engine import Field, Schema
from facegraph.plugins.mappers.linear import LinearMapper
from facegraph.plugins.mappers.mlp import MlpMapper


def test_or_keeps_the_order_and_the_right_side_replaces_a_field_where_it_stood():
    base = Schema(a=Field(int, 1, "a"), b=Field(int, 2, "b"))
    merged = base | Schema(c=Field(int, 3, "c")) | Schema(a=Field(int, 9, "a again"))
    assert list(merged.fields) == ["a", "b", "c"] and merged.fields["a"].default == 9
    assert list(base.fields) == ["a", "b"] and base.fields["a"].default == 1      # operands untouched


def test_file_mappers_share_the_face_and_control_fields():
    assert list(LinearMapper.config_schema.fields) == ["path", "face", "clamp", "control_port", "control_host",
                                                      "control_allow"]
    assert list(MlpMapper.config_schema.fields) == ["model", "face", "backend", "calibration", "dir", "control_port",
                                                   "control_host", "control_allow"]
    assert LinearMapper.config_schema.fields["face"] is MlpMapper.config_schema.fields["face"]
