"""Other people of a rig's topology (rigs/people.py) and training renders on them (dataset.PeopleSpec)."""

from __future__ import annotations

import numpy as np
import pytest

from facegraph.plugins.rigs.people import (MAX_SHIFT, PERFORMER_STREAM, RMS_SHIFT, TRAINING_STREAM, face_size,
                                           varied_person)
from facegraph.plugins.rigs.render import Renderer
from facegraph.plugins.rigs.view import View
from facegraph.plugins.training.dataset import PeopleSpec, build_features
from facegraph.plugins.training.stage1 import resolve


def test_a_person_is_a_bounded_smooth_change_of_shape_and_colour(rig):
    geometry = rig.geometry()
    size = face_size(geometry.neutral)
    person = varied_person(geometry, 3)
    shift = np.linalg.norm(person.offset, axis=1)
    assert np.sqrt((shift ** 2).mean()) == pytest.approx(RMS_SHIFT * size, rel=0.15)
    assert shift.max() <= MAX_SHIFT * size + 1e-5
    # smooth: neighbouring vertices (a triangle's corners) move nearly alike
    t = geometry.triangles
    edge = np.linalg.norm(geometry.neutral[t[:, 0]] - geometry.neutral[t[:, 1]], axis=1)
    stretch = np.linalg.norm(person.offset[t[:, 0]] - person.offset[t[:, 1]], axis=1)
    assert np.median(stretch / np.maximum(edge, 1e-6)) < 0.1
    assert not np.allclose(person.colors, geometry.colors) and ((0 <= person.colors) & (person.colors <= 1)).all()
    moved = person.moved(geometry)
    assert moved["rms_percent"] == pytest.approx(100 * RMS_SHIFT, rel=0.15)


def test_people_are_deterministic_per_seed_and_stream(rig):
    geometry = rig.geometry()
    a, b = varied_person(geometry, 5), varied_person(geometry, 5)
    assert np.array_equal(a.offset, b.offset) and np.array_equal(a.colors, b.colors)
    assert not np.allclose(a.offset, varied_person(geometry, 6).offset)
    assert not np.allclose(a.offset, varied_person(geometry, 5, stream=PERFORMER_STREAM).offset)
    assert TRAINING_STREAM != PERFORMER_STREAM
    still = varied_person(geometry, 5, strength=0.0)
    assert not still.offset.any() and np.array_equal(still.colors, geometry.colors)


def test_a_person_renders_as_another_face(rig):
    geometry = rig.geometry()
    renderer = Renderer.for_rig(rig, 128)
    neutral = np.zeros(len(rig.names), np.float32)
    person = varied_person(geometry, 1)
    own = renderer.render(neutral)
    other = renderer.render_vertices(person.deformed(geometry, neutral), colors=person.colors)
    assert np.abs(own.astype(int) - other.astype(int)).mean() > 5


@pytest.mark.requires_model
def test_each_sample_is_read_against_its_own_persons_neutral_in_its_camera(rig):
    """A neutral expression on a varied person reads as no expression: its reference is that person under
    that camera and light; the rig's own frontal neutral would leave the person's shape in the offsets."""
    info = resolve("geometry")
    zeros = np.zeros((4, len(rig.names)), np.float32)
    view = View(light_azimuth=20, zoom=0.95, background=(0.3, 0.3, 0.3))
    people = PeopleSpec(strength=1.5, group=2)
    on_people = build_features(rig, zeros, info, workers=1, views=[view] * 4, people=people)
    on_rig = build_features(rig, zeros, info, workers=1, views=[view] * 4)
    assert on_people.found.all() and on_rig.found.all()
    # without people the rig's own neutral is read under the same camera too: both read no expression
    assert np.abs(on_people.features).mean() < 0.02 and np.abs(on_rig.features).mean() < 0.02
    rig_neutral = build_features(rig, zeros[:1], info, workers=1)           # the rig's frontal default camera
    person_neutral = build_features(rig, zeros[:1], info, workers=1, people=people, neutral="generic")
    generic_rig = build_features(rig, zeros[:1], info, workers=1, neutral="generic")
    assert np.abs(person_neutral.features - generic_rig.features).mean() > 0.2   # another face shape
    assert np.abs(rig_neutral.features).max() < 1e-6
    # the appearance channel reads the person's own neutral look too
    looks = build_features(rig, zeros[:2], resolve("appearance"), workers=1, people=people)
    assert np.abs(looks.features).max() < 1e-4


@pytest.mark.requires_model
def test_a_turned_sample_is_read_against_the_persons_frontal_neutral_under_its_light(rig):
    """As live: the neutral is the resting face seen by the same camera, not turned with each frame."""
    from facegraph.plugins.rigs.render import Renderer
    from facegraph.plugins.training.stage1 import Stage1

    turned = View(yaw=12, pitch=-6, roll=4, light_azimuth=25)
    weights = np.zeros((1, len(rig.names)), np.float32)
    weights[0, rig.names.index("AU26")] = 0.8
    people = PeopleSpec(strength=1.0, group=1)
    got = build_features(rig, weights, resolve("geometry"), workers=1, views=[turned], people=people, mirror=False)
    person = people.person(rig.geometry(), 0)
    renderer = Renderer.for_rig(rig, 256)
    stage1 = Stage1.create("geometry")
    stage1.use_neutral(renderer.render_vertices(rig.geometry().neutral + person.offset, View(light_azimuth=25),
                                                colors=person.colors))
    expected = stage1.from_image(renderer.render_vertices(person.deformed(rig.geometry(), weights[0]), turned,
                                                          colors=person.colors))
    assert np.allclose(got.features[0], expected, atol=1e-4)


def test_identity_people_are_coefficient_rows_of_modes(rig, tmp_path):
    geometry = rig.geometry()
    modes = np.zeros((2,) + geometry.neutral.shape, np.float32)
    modes[0, :, 0] = 0.1
    np.savez(tmp_path / "modes.npz", modes=modes)
    spec = PeopleSpec(group=3, modes=str(tmp_path / "modes.npz"), coefficients=((2.0, 0.0), (0.0, 1.0)))
    first = spec.person(geometry, 0)
    assert np.allclose(first.offset[:, 0], 0.2) and np.array_equal(first.colors, geometry.colors)
    assert not spec.person(geometry, 1).offset.any()
    np.savez(tmp_path / "bad.npz", modes=modes[:, :10])
    with pytest.raises(Exception, match="identity modes for 10 vertices"):
        PeopleSpec(modes=str(tmp_path / "bad.npz"), coefficients=((1.0, 0.0),)).person(geometry, 0)
