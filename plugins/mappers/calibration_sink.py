"""sink.calibration: runs the calibration routine (routine.py) on a mapper's input and saves the fit.

Wired to the same Expression a mapper.mlp reads (`facegraph calibrate GRAPH --name NAME` inserts
it; docs/calibration.md). It prompts (stdout, and `status()` for a page), collects the holds,
fits the performer (adapt.py, well under a second) and saves `<name>.mapper.json` beside the
regressor's `<name>.json` in the calibration store, then stops the graph. With `neutral_port`
(the regressor's capture trigger) the neutral hold also captures the regressor's neutral under
the same name. Cancelling (Ctrl-C, or the graph ending before the last pose) saves nothing and
puts the regressor's previous `<name>.json` back, so the old calibration is kept whole.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

from facegraph.engine import ConfigError, Field, Input, NodeError, Schema, Sink
from facegraph.values.face import Expression
from facegraph.values.ports import EXPRESSION
from facegraph.plugins.calibration import store as store
from facegraph.plugins.mappers import adapt, calibration
from facegraph.plugins.mappers.base import FACE_FIELD, column_index
from facegraph.plugins.mappers.seats import Seat
from facegraph.plugins.mappers.mapper_files import MapperFileError
from facegraph.plugins.mappers.poses import Pose, poses_for
from facegraph.plugins.mappers.routine import Routine

log = logging.getLogger("facegraph")


class NeutralBackup:
    """The regressor's saved neutral before a routine captures a new one, to put back on cancel."""

    def __init__(self, folder: Path, name: str):
        self.path = store.calibration_path(folder, name)
        self.old = self.path.read_bytes() if self.path.is_file() else None

    def restore(self) -> None:
        try:
            if self.old is None:
                self.path.unlink(missing_ok=True)
            else:
                self.path.write_bytes(self.old)
        except OSError as exc:
            log.error("calibration: could not put back %s: %s", self.path, exc.strerror or exc)


def rig_shapes(model_path: str, rig_path: str, names: tuple[str, ...]):
    """The rig's shapes (with their ARKit names) for choosing poses: the given rig, the rig.yaml beside the
    mapper, else the mapper's own names read as ARKit names."""
    from facegraph.values.arkit import NAMES as ARKIT
    from facegraph.plugins.rigs.rig import Shape, load_rig

    path = Path(rig_path) if rig_path else Path(model_path).parent / "rig.yaml"
    if path.is_file():
        rig = load_rig(path)
        if tuple(rig.names) != names:
            raise ConfigError("rig", f"{path}: its shapes are not the mapper's outputs ({len(rig.names)} against "
                                     f"{len(names)}); give the mapper's own rig")
        return rig.shapes
    if rig_path:
        raise ConfigError("rig", f"no such file {rig_path!r}")
    return [Shape(n, arkit=(n,) if n in ARKIT else ()) for n in names]


def choose(poses: list[Pose], wanted: list[str]) -> list[Pose]:
    if not wanted:
        return poses
    by_name = {p.name: p for p in poses}
    unknown = [w for w in wanted if w not in by_name]
    if unknown:
        raise ConfigError("poses", f"no pose {unknown[0]!r} for this rig; choose from {', '.join(by_name)}")
    return [by_name[w] for w in wanted]


class CalibrationSession:
    """One run of the routine on a mapper file: feed it packets of the mapper's input, then read `outcome`.

    Shared by sink.calibration (the CLI) and sink.preview (the page's button). `trigger` starts the
    regressor's neutral capture (None: the routine's neutral calibrates the mapper only);
    `outcome` is None while it runs, then ("saved", path) or ("failed", why).
    """

    def __init__(self, name: str, model: str, rig: str = "", folder: str = "", poses: list[str] = (),
                 countdown: float = 2.0, hold: float = 2.0, retries: int = 1, face="largest",
                 trigger=None, say=lambda text: None):
        self.name, self.model_path, self.seat, self.say = name, model, Seat(face), say
        model_proto, digest, self.solve = load_mapper_model(model)
        self.identity = calibration.identity(model_proto, digest)
        meta = {p.key: p.value for p in model_proto.metadata_props}
        self.input_names = tuple(json.loads(meta["input_names"]))
        shapes = tuple(self.identity["shapes"])
        self.poses = choose(poses_for(rig_shapes(model, rig, shapes)), list(poses))
        self.folder = store.calibrations_dir(folder)
        self.backup = NeutralBackup(self.folder, name) if trigger is not None else None
        self.routine = Routine(self.poses, self.solve, countdown, hold, retries, trigger, say, len(shapes))
        self.columns: dict = {}
        self.outcome: tuple[str, str] | None = None
        say(f"calibrating {model} to '{name}': a neutral, then {len(self.poses)} poses "
            f"({countdown:g} s to get ready, {hold:g} s to hold each)")

    def feed(self, packet) -> bool:
        """One packet of Expression; True once the routine has ended (saved or not)."""
        if self.outcome is not None:
            return True
        expression = packet.value
        if not isinstance(expression, Expression):
            raise ValueError(f"expected an Expression, found {type(expression).__name__}")
        face = self.seat.pick(expression)
        values = meta = None
        if face is not None:
            if face.names not in self.columns:
                self.columns[face.names] = column_index(self.input_names, face.names, "calibration")
            index = self.columns[face.names]
            values = face.values if index is None else face.values[index]
            meta = face.meta
        self.routine.feed(packet.t, values, meta)
        if self.routine.finished:
            self._finish()
        return self.outcome is not None

    def cancel(self, why: str = "cancelled") -> None:
        """Stop now: nothing saved, the regressor's previous neutral put back."""
        if self.outcome is None:
            self.routine.cancel()
            self._give_up(f"{why} at step {self.routine.index + 1} of {len(self.routine.steps)} "
                          f"({self.routine.step.name}); the previous calibration is kept")

    def status(self) -> dict:
        out = self.routine.status()
        out["outcome"] = list(self.outcome) if self.outcome else None
        out["name"] = self.name if self.outcome else out["name"]
        return out

    def _finish(self) -> None:
        routine = self.routine
        if routine.phase != "done":
            self._give_up(routine.message)
            return
        started = time.monotonic()
        fitted = adapt.fit_performer(self.solve, routine.neutral, routine.readings)
        seconds = time.monotonic() - started
        try:
            path = calibration.save(self.folder, self.name, self.model_path, self.identity, fitted, seconds)
        except (OSError, store.CalibrationFileError) as exc:
            self._give_up(f"not saved to {self.folder}: {getattr(exc, 'strerror', None) or exc}")
            return
        skipped = f"; skipped: {', '.join(n for n, _ in routine.skipped)}" if routine.skipped else ""
        self.outcome = ("saved", str(path))
        self.say(f"saved {path} ({len(routine.readings)} poses in {routine.elapsed:.0f} s, "
                 f"fitted in {seconds:.2f} s{skipped})")

    def _give_up(self, message: str) -> None:
        if self.backup is not None:
            self.backup.restore()
        self.outcome = ("failed", message)
        self.say(f"calibration not saved: {message}")


def load_mapper_model(path: str):
    """(ONNX model, SHA-256, TrainedSolve) of a mapper file; MapperFileError naming what is wrong."""
    model, digest = calibration.read_model(path)
    return model, digest, calibration.trained_solve(model, path)


class CalibrationSink(Sink):
    """Prompts a neutral and up to 15 poses, fits the mapper to the performer and saves it by `name`."""

    type_name = "sink.calibration"
    inputs = {"expression": Input(EXPRESSION, "the stage-1 coefficients the mapper reads")}
    config_schema = Schema(
        name=Field(str, doc="calibration name to save under (the regressor's neutral and the mapper's fit)",
                   check=store.check_name),
        model=Field(str, doc="the mapper file (mapper.mlp `model`) to calibrate", file="read"),
        rig=Field(str, "", "rig.yaml of the mapper's shapes (default: the one beside the mapper)", file="read"),
        dir=Field(str, "", "calibrations folder; default: calibrations/ under the user's data dir"),
        poses=Field(list, [], "pose names to prompt (default: every pose the rig has, at most 15)", items=str),
        countdown=Field(float, 2.0, "seconds between a prompt and its hold", min=0.0, max=30.0),
        hold=Field(float, 2.0, "seconds of frames per hold", min=0.2, max=30.0),
        retries=Field(int, 1, "times a failed hold is asked again before it is skipped", min=0, max=5),
        neutral_host=Field(str, "127.0.0.1", "the regressor's capture trigger host"),
        neutral_port=Field(int, 0, "the regressor's capture trigger port (0: do not capture its neutral)",
                           min=0, max=65535),
        neutral_address=Field(str, "/facegraph/neutral", "the regressor's capture trigger address"),
        face=FACE_FIELD,
        say=Field(bool, True, "print the prompts on stdout"),
        stop=Field(bool, True, "stop the graph when the routine ends"),
    )

    @classmethod
    def _model(cls, config):
        try:
            return load_mapper_model(config.model)
        except MapperFileError as exc:
            raise ConfigError("model", str(exc)) from None

    @classmethod
    def check_config(cls, config) -> None:
        model, digest, _ = cls._model(config)
        shapes = calibration.identity(model, digest)["shapes"]
        choose(poses_for(rig_shapes(config.model, config.rig, tuple(shapes))), config.poses)

    @classmethod
    def input_types(cls, config):
        model, _, _ = cls._model(config)
        regressor = {p.key: p.value for p in model.metadata_props}.get("regressor", "")
        return {"expression": EXPRESSION.of(regressor) if regressor else EXPRESSION}

    def open(self, ctx):
        super().open(ctx)
        c = self.config
        trigger = self._trigger if c.neutral_port else None
        try:
            self.session = CalibrationSession(c.name, c.model, c.rig, c.dir, c.poses, c.countdown, c.hold, c.retries,
                                              c.face, trigger, self._say)
        except MapperFileError as exc:
            raise NodeError(f"config 'model': {exc}") from None

    @property
    def outcome(self):
        return self.session.outcome

    def _say(self, text: str) -> None:
        if self.config.say:
            print(text, flush=True)

    def _trigger(self) -> None:
        from facegraph.plugins.preview.controls import send_neutral

        send_neutral(self.config.neutral_host, self.config.neutral_port, self.config.neutral_address)

    def process(self, packets):
        if self.session.feed(packets["expression"]) and self.config.stop:
            self.ctx.request_stop()
        return None

    def close(self):
        session = getattr(self, "session", None)
        if session is not None and session.routine.started is not None:   # it ran: say how it ended
            session.cancel("the graph ended")
