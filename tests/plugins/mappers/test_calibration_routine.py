"""The calibration routine's steps on the frames' clock (routine.py) and a session's save or give-up (calibration_sink.py)."""

from __future__ import annotations

import numpy as np
import pytest

from facegraph.engine.packet import Packet
from facegraph.plugins.mappers import calibration
from facegraph.plugins.mappers.calibration_sink import CalibrationSession
from facegraph.plugins.mappers.routine import Routine
from tests.support.calibration import INPUTS, REGRESSOR, SHAPES, poses, trained_face, write_mapper
from tests.support.mappers import expression

FPS = 10


@pytest.fixture
def mapper(tmp_path):
    path = tmp_path / "mapper.onnx"
    write_mapper(path, trained_face())
    return str(path)


def perform(routine: Routine, act, seconds: float = 60.0, meta=None) -> None:
    """Feed frames at FPS until the routine ends: act(step name, attempt) gives the weights held (None: no face)."""
    rng = np.random.default_rng(0)
    face = trained_face()
    for n in range(int(seconds * FPS)):
        if routine.finished:
            return
        step = routine.step
        w = act(step.name, routine.attempt)
        values = None if w is None else face.read(np.asarray(w), rng)[0]
        routine.feed(n / FPS, values, meta(n) if meta else None)


def holding(name: str, attempt: int):
    """A performer who does as asked: the prompted shapes at 0.8, rest otherwise."""
    w = np.zeros(len(SHAPES))
    for i in {"jaw open": [0], "smile": [1, 2], "eyes closed": [3, 4]}.get(name, []):
        w[i] = 0.8
    return w


def routine_for(mapper, **kw):
    lines = []
    solve = calibration.trained_solve(calibration.read_model(mapper)[0], mapper)
    routine = Routine(poses(mapper), solve, countdown=1.0, hold=1.0, say=lines.append, shapes=len(SHAPES), **kw)
    return routine, lines


def test_the_prompts_advance_through_neutral_and_poses_on_the_frames_clock(mapper):
    routine, lines = routine_for(mapper)
    perform(routine, holding)
    assert routine.phase == "done"
    assert [r.name for r in routine.readings] == ["jaw open", "smile", "eyes closed"]
    assert lines[0] == "[1/4] Relax your face and look at the camera - in 1 s"
    assert lines.count("  ok") == 4 and lines[-1] == "  ok"
    assert 7.5 <= routine.elapsed <= 8.5            # 4 steps of a 1 s countdown and a 1 s hold
    assert len(routine.neutral) >= 9
    status = routine.status()
    assert status["steps"] == 4 and status["phase"] == "done" and status["held"] == ["jaw open", "smile", "eyes closed"]


def test_a_faceless_hold_is_asked_again_then_skipped(mapper):
    routine, lines = routine_for(mapper)
    perform(routine, lambda name, attempt: None if name == "smile" else holding(name, attempt))
    assert routine.phase == "done"
    assert [r.name for r in routine.readings] == ["jaw open", "eyes closed"]
    assert "  smile: the face was seen in 0 of 10 frames; once more" in lines
    assert "[3/4] Smile broadly, both corners up (again) - in 1 s" in lines
    assert routine.skipped == [("smile", "the face was seen in 0 of 10 frames")]


def test_a_pose_that_stays_at_neutral_is_asked_again(mapper):
    routine, lines = routine_for(mapper)
    perform(routine, lambda name, attempt: np.zeros(len(SHAPES)) if (name, attempt) == ("jaw open", 0)
            else holding(name, attempt))
    assert "  jaw open: the face did not move away from the neutral; once more" in lines
    assert [r.name for r in routine.readings] == ["jaw open", "smile", "eyes closed"]


def test_without_a_neutral_the_routine_fails(mapper):
    routine, lines = routine_for(mapper)
    perform(routine, lambda name, attempt: None if name == "neutral" else holding(name, attempt))
    assert routine.phase == "failed"
    assert routine.message.startswith("neutral: the face was seen in 0 of 10 frames; the routine needs a neutral")


def test_the_neutral_hold_starts_the_capture_and_keeps_only_frames_read_after_it(mapper):
    fired = []
    routine, _ = routine_for(mapper, trigger=lambda: fired.append(True))
    done_at = {}

    def meta(n):   # the regressor finishes its capture 7 frames after the trigger
        if fired and "n" not in done_at:
            done_at["n"] = n + 7
        return {"captures": int("n" in done_at and n >= done_at["n"])}
    perform(routine, holding, meta=meta)
    assert fired == [True] and routine.phase == "done"
    assert 10 <= len(routine.neutral) <= 12           # a full 1 s hold from the capture on


def test_a_capture_that_never_finishes_is_asked_again_then_fails(mapper):
    routine, lines = routine_for(mapper, trigger=lambda: None)
    perform(routine, holding, meta=lambda n: {"captures": 0})
    assert routine.phase == "failed"
    assert "the regressor did not capture the neutral" in routine.message


# --- a session: saves, or puts the regressor's old neutral back ---------------------------
def feed_session(session: CalibrationSession, act, frames: int) -> None:
    rng = np.random.default_rng(1)
    for n in range(frames):
        w = act(session.routine.step.name, session.routine.attempt)
        values = expression(trained_face().read(w, rng)[0], names=INPUTS, regressor=REGRESSOR)
        values.faces[0].meta["captures"] = 1 if n > 12 else 0   # the capture lands at frame 13
        if session.feed(Packet(values, n, n / FPS, "cam")):
            return


def test_a_session_saves_the_fit_beside_the_neutral(mapper, tmp_path):
    fired = []
    session = CalibrationSession("me", mapper, folder=str(tmp_path), poses=["jaw open", "smile"], countdown=1.0,
                                 hold=1.0, trigger=lambda: fired.append(1))
    feed_session(session, holding, 200)
    assert session.outcome == ("saved", str(tmp_path / "me.mapper.json")) and fired == [1]
    assert session.status()["outcome"][0] == "saved"


@pytest.mark.parametrize("old", [b'{"format": "facegraph.calibration", "old": true}\n', None])
def test_cancelling_keeps_the_previous_calibration(mapper, tmp_path, old):
    neutral, mine = tmp_path / "me.json", tmp_path / "me.mapper.json"
    if old is not None:
        neutral.write_bytes(old)
    mine.write_text("the previous fit")
    session = CalibrationSession("me", mapper, folder=str(tmp_path), countdown=1.0, hold=1.0,
                                 trigger=lambda: neutral.write_text("a new capture"))
    feed_session(session, holding, 40)                   # into the poses: the new neutral is on disk
    assert neutral.read_text() == "a new capture"
    session.cancel()
    assert session.outcome[0] == "failed" and "the previous calibration is kept" in session.outcome[1]
    assert (neutral.read_bytes() if neutral.exists() else None) == old
    assert mine.read_text() == "the previous fit"
