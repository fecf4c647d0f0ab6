"""`rig train --engine ray`: the render + stage-1 data set on Ray actors, the same rows as the local pool.

    features, found = ray_features(rig, weights, info, size, workers, model, views, neutral, address, report)

Each actor is one worker of the render pool (render_pool.py): it builds its renderer and stage 1 once
(render_pool.py's `init_worker`) and then renders chunks of CHUNK samples with `render_chunk`, the very
functions the local pool runs. Results are placed by their start index, never in completion
order, and every sample is an unrelated still (image mode), so the data set does not depend on
which actor rendered what: it equals the local pool's bit for bit for the same seed.

No shared file system: the rig's folder (rig.yaml, its glTF/OBJ and buffers, at most 256 MB)
travels as a zip, and the face model bundle and the files the regressor reads (its config fields
declared `file="read"`: `--regressor-model`, `--mean-std`, a neutral image) as bytes, through Ray's object store; each actor unpacks them into a temporary
folder on its node. An actor whose process dies is replaced and its chunks rendered again.
"""

from __future__ import annotations

import dataclasses
import io
import shutil
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from facegraph.engine.errors import FacegraphError
from facegraph.engine.files import read_limited

from facegraph.plugins.training import render_pool
from facegraph.plugins.training.stage1 import Stage1Info

MAX_RIG_BYTES = 256 * 1024 * 1024
RESTARTS = 3          # lost actors replaced, per worker, before giving up (each reruns only its chunks)
IN_FLIGHT = 2         # chunks queued per actor: the next is ready when one finishes


def zip_folder(folder: Path, limit: int = MAX_RIG_BYTES) -> bytes:
    """The regular files under `folder` as a zip (stored, not compressed: meshes are binary already)."""
    buffer, total = io.BytesIO(), 0
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_STORED) as archive:
        for path in sorted(folder.rglob("*")):
            if not path.is_file() or path.is_symlink() or "__pycache__" in path.parts:
                continue
            total += path.stat().st_size
            if total > limit:
                raise FacegraphError(f"{folder}: the rig folder holds over {limit:,} bytes; --engine ray ships the "
                                     "whole folder to its workers, so keep the rig in a folder of its own")
            archive.write(path, path.relative_to(folder).as_posix())
    return buffer.getvalue()


def _file_bytes(value: str, what: str) -> tuple[str, bytes]:
    try:
        return Path(value).name, read_limited(value, MAX_RIG_BYTES, what)
    except OSError as exc:
        raise FacegraphError(f"{value}: cannot read the {what} to ship it to Ray workers: {exc.strerror or exc}") from None


class RenderActor:
    """One render worker on a Ray node: the shipped files unpacked, then render_pool.py's worker state."""

    def __init__(self, rig_zip: bytes, rig_file: str, size: int, info: Stage1Info, model: tuple | None,
                 store_models: dict[str, bytes], files: dict, neutral: str,
                 mirror: bool = False, people=None):
        from facegraph.engine.batch.ray import install_shipped_models

        self.folder = Path(tempfile.mkdtemp(prefix="facegraph-ray-rig-"))
        with zipfile.ZipFile(io.BytesIO(rig_zip)) as archive:
            archive.extractall(self.folder / "rig")
        model_path = ""
        if model is not None:     # a .task bundle the user gave by path
            model_path = str(self.folder / model[0])
            Path(model_path).write_bytes(model[1])
        else:                     # the model store's: into this node's store unless it has it verified
            install_shipped_models(store_models, self.folder)
        config = dict(info.config)
        for key, (name, data) in files.items():
            path = self.folder / "files" / key / name
            path.parent.mkdir(parents=True)
            path.write_bytes(data)
            config[key] = str(path)
        info = dataclasses.replace(info, config=config)
        render_pool.init_worker(str(self.folder / "rig" / rig_file), size, info, model_path, neutral, mirror, people)

    def render(self, start: int, weights: np.ndarray, views: list | None):
        return render_pool.render_chunk((start, weights, views))

    def __del__(self):
        shutil.rmtree(getattr(self, "folder", ""), ignore_errors=True)


def _model_bytes(model: str):
    """(None, {store name: bytes}) for model '', or ((name, bytes) of the user's .task, {})."""
    from facegraph.engine import models
    from facegraph.plugins.face.mediapipe.bundle import MODEL_NAME

    if model:
        return _file_bytes(model, "face model bundle"), {}
    return None, {MODEL_NAME: models.ensure(MODEL_NAME).read_bytes()}


def ray_features(rig, weights: np.ndarray, info: Stage1Info, size: int, workers: int, model: str,
                 views: list | None, neutral: str, address: str | None,
                 report: Callable[[int], None], mirror: bool = False, people=None) -> tuple[np.ndarray, np.ndarray]:
    """(features, found) for every weight row, rendered by `workers` Ray actors."""
    from facegraph.engine.batch.ray_support import connect

    rig_folder = Path(rig.path).resolve().parent
    rig_zip = zip_folder(rig_folder)
    rig_file = Path(rig.path).resolve().relative_to(rig_folder).as_posix()
    schema = info.regressor_class().config_schema.fields   # the files it reads: declared file="read"
    files = {key: _file_bytes(str(value), f"regressor's {key} file")
             for key, value in info.config.items() if value and key in schema and schema[key].file == "read"}
    user_model, store_models = _model_bytes(model)
    n = len(weights)
    features = np.full((n, len(info.names)), np.nan, np.float32)
    found = np.zeros(n, bool)
    ray = connect(address, num_cpus=workers)
    try:
        # no max_restarts: Ray would warn that restarts need the arguments kept in the object store;
        # a lost actor is replaced here instead, and only its chunks are rendered again
        actor_class = ray.remote(num_cpus=1)(RenderActor)
        rig_ref, model_ref, files_ref = ray.put(rig_zip), ray.put(store_models), ray.put(files)

        def new_actor():
            return actor_class.remote(rig_ref, rig_file, size, info, user_model, model_ref, files_ref, neutral,
                                      mirror, people)

        actors = [new_actor() for _ in range(workers)]
        chunks = [(s, weights[s:s + render_pool.CHUNK], views[s:s + render_pool.CHUNK] if views else None)
                  for s in range(0, n, render_pool.CHUNK)]
        queue, pending, done, replaced = iter(chunks), {}, 0, 0

        def submit(slot: int, chunk) -> None:
            pending[actors[slot].render.remote(*chunk)] = (slot, actors[slot], chunk)

        for slot in range(workers):
            for _ in range(IN_FLIGHT):
                chunk = next(queue, None)
                if chunk is not None:
                    submit(slot, chunk)
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            slot, actor, chunk = pending.pop(ready[0])
            try:
                start, out, ok = ray.get(ready[0])
            except ray.exceptions.RayActorError:   # its process or node died: a new actor, the chunk again
                if actors[slot] is actor:
                    replaced += 1
                    if replaced > RESTARTS * workers:
                        raise FacegraphError(f"Ray render workers died {replaced} times; giving up") from None
                    actors[slot] = new_actor()
                submit(slot, chunk)
                continue
            except ray.exceptions.RayTaskError as exc:   # the worker's FacegraphError (a broken rig, a model)
                cause = exc.cause if isinstance(getattr(exc, "cause", None), FacegraphError) else None
                raise FacegraphError(str(cause) if cause else f"Ray render worker: {exc}".splitlines()[0]) from None
            except ray.exceptions.RayError as exc:
                raise FacegraphError(f"Ray render worker lost: {type(exc).__name__}: {exc}".splitlines()[0]) from None
            features[start:start + len(out)], found[start:start + len(out)] = out, ok
            done += len(out)
            report(done)
            chunk = next(queue, None)
            if chunk is not None:
                submit(slot, chunk)
    finally:
        ray.shutdown()
    return features, found

