"""The render pool's worker: one renderer + stage 1 per worker process (or Ray actor), rendering chunks of samples.

dataset.py's process pool and ray_pool.py's actors both run `init_worker` once and then
`render_chunk` per chunk of CHUNK samples, so the two engines give the same rows.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from facegraph.engine.errors import FacegraphError
from facegraph.plugins.rigs.view import FRONTAL
from facegraph.plugins.training.stage1 import Stage1, Stage1Info

if TYPE_CHECKING:   # the annotation only: dataset.py imports this module
    from facegraph.plugins.training.dataset import PeopleSpec

CHUNK = 32  # samples per pool task: small enough for a live progress line, big enough to amortise IPC

_worker: dict = {}


def init_worker(rig_path: str, size: int, info: Stage1Info, model: str, neutral: str = "rig",
                 mirror: bool = False, people: PeopleSpec | None = None) -> None:
    """Build this worker's renderer and stage 1. A failure is kept and raised by the first task:
    a Pool replaces a worker whose initializer raises, forever, so raising here would hang."""
    try:
        _build_worker(rig_path, size, info, model, neutral, mirror, people)
    except Exception as exc:  # any failure: the parent re-raises it from the first chunk
        _worker.clear()
        # as a plain FacegraphError: it must survive pickling back to the parent (ConfigError's does not)
        message = str(exc) if isinstance(exc, FacegraphError) else f"render worker: {type(exc).__name__}: {exc}"
        _worker["error"] = FacegraphError(message)


def _build_worker(rig_path: str, size: int, info: Stage1Info, model: str, neutral: str, mirror: bool,
                  people: PeopleSpec | None = None) -> None:
    from facegraph.plugins.rigs.render import Renderer
    from facegraph.plugins.rigs.rig import load_rig

    _worker.pop("error", None)
    rig = load_rig(rig_path)
    renderer = Renderer.for_rig(rig, size)
    stage1 = Stage1(info, model, mirror)
    if stage1.takes_neutral and neutral == "rig":   # with people, each person's replaces it: this checks the framing
        stage1.use_neutral(renderer.render(np.zeros(len(rig.names), np.float32)))  # the rig's own neutral
    _worker["renderer"], _worker["stage1"] = renderer, stage1
    _worker["people"], _worker["neutral"] = people, neutral
    # whose face is rendered (person index, Person; None: the rig's), and whose neutral under which camera is
    # the reference now (the rig's, frontal: just read) and whether it could be read
    _worker["person"], _worker["neutral_key"], _worker["neutral_usable"] = (None, None), (None, FRONTAL), True


def neutral_view(view):
    """The camera of `view` with the head turned to the front: how a live neutral is seen (the same camera,
    light and framing; a resting face captured or estimated near frontal while each frame turns its own way)."""
    from dataclasses import replace

    return replace(view, yaw=0.0, pitch=0.0, roll=0.0)


def _render(renderer, person, weights: np.ndarray, view):
    """A sample on `person`'s face (None: the rig's own)."""
    if person is None:
        return renderer.render(weights, view)
    return renderer.render_vertices(person.deformed(renderer.geometry, weights), view, colors=person.colors)


def _read_neutral(renderer, stage1, person, view, neutral: str) -> bool:
    """Read `person`'s neutral (None: the rig's), in this view's camera with the head frontal, as the reference;
    False when the tracker finds no face or the regressor cannot align it."""
    if not (stage1.takes_neutral and neutral == "rig"):
        return True
    try:
        stage1.use_neutral(_render(renderer, person, np.zeros(len(renderer.geometry.deltas), np.float32),
                                   neutral_view(view)))
    except (FacegraphError, ValueError):
        return False
    return True


def render_chunk(task: tuple[int, np.ndarray, list | None]) -> tuple[int, np.ndarray, np.ndarray]:
    start, weights, views = task
    if "error" in _worker:
        raise _worker["error"]
    renderer, stage1, people = _worker["renderer"], _worker["stage1"], _worker["people"]
    out = np.full((len(weights), len(stage1.names)), np.nan, np.float32)
    found = np.zeros(len(weights), bool)
    for i, w in enumerate(weights):
        view = views[i] if views else FRONTAL
        index = None if people is None else (start + i) // people.group
        if index != _worker["person"][0]:
            _worker["person"] = (index, people.person(renderer.geometry, index))
        person = _worker["person"][1]
        key = (index, neutral_view(view))
        if key != _worker["neutral_key"]:   # another face, or another camera: its neutral is the reference
            _worker["neutral_key"] = key
            _worker["neutral_usable"] = _read_neutral(renderer, stage1, person, view, _worker["neutral"])
        if not _worker["neutral_usable"]:
            continue
        coefficients = stage1.from_image(_render(renderer, person, w, view))
        if coefficients is not None:
            out[i], found[i] = coefficients, True
    return start, out, found
