"""The preview page in a real headless Chromium (Debian's package, driven by Playwright).

Skipped with the reason where Chromium or Playwright is missing; CI sets FACEGRAPH_REQUIRE_BROWSER=1,
which turns that skip into a failure.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import ClassVar

import cv2
import numpy as np
import pytest

from facegraph.engine import Field, Output, Schema, Source, testing
from facegraph.engine.ports import FRAME
from tests.support import REPO, free_port
from tests.support.preview import Running, Steered, browser_or_skip, wait_for

BACKGROUND = np.array([0x42, 0x3c, 0x3a])   # the 3D view's clear colour, BGR


@pytest.fixture(scope="module")
def browser():
    playwright, browser = browser_or_skip()
    yield browser
    browser.close()
    playwright.stop()


@pytest.fixture
def page(browser):
    context = browser.new_context(viewport={"width": 1100, "height": 800})
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    yield page
    context.close()
    assert not errors, errors


def until(page, predicate: str, timeout: float = 30_000) -> None:
    """Wait for a JS arrow function over `window.facegraphPreview` (named `v`) to hold."""
    page.wait_for_function(f"() => {{ const v = window.facegraphPreview; return !!v && ({predicate}); }}",
                           timeout=timeout)


def bars(page) -> dict[str, str]:
    return page.eval_on_selector_all("#bars .bar", "rows => Object.fromEntries(rows.map(r => [r.dataset.name, r.dataset.value]))")


def rig_pixels(page) -> np.ndarray:
    """The 3D canvas after the next two animation frames (the last state drawn), as a BGR image."""
    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    return cv2.imdecode(np.frombuffer(page.locator("#rig").screenshot(), np.uint8), cv2.IMREAD_COLOR)


def spec(bucket: str, **config) -> dict:
    return {"version": 1, "mode": "live", "nodes": [
        {"id": "src", "type": "testing.steered", "config": {"bucket": bucket, "fps": 30}},
        {"id": "pv", "type": "sink.preview", "inputs": {"frame": "src.frame", "weights": "src.weights"},
         "config": config}]}


def test_the_frame_updates_and_the_bars_follow_the_weights(page):
    Steered.state["bars"] = {"jawOpen": 0.0, "mouthSmileLeft": 0.25, "eyeBlinkRight": 0.75}
    with Running(spec("bars")) as run:
        page.goto(run.url)
        until(page, "v.frames >= 2")
        first = page.eval_on_selector("#frame", "c => [c.dataset.seq, c.getContext('2d').getImageData(80, 60, 1, 1).data.join()]")
        until(page, f"document.getElementById('frame').dataset.seq !== '{first[0]}'")
        later = page.eval_on_selector("#frame", "c => [c.dataset.seq, c.getContext('2d').getImageData(80, 60, 1, 1).data.join()]")
        assert later[1] != first[1], "the frame's pixels did not change"
        assert page.eval_on_selector("#frame", "c => [c.width, c.height]") == [160, 120]
        for values in ({"jawOpen": 0.0, "mouthSmileLeft": 0.25, "eyeBlinkRight": 0.75},
                       {"jawOpen": 1.0, "mouthSmileLeft": 0.125, "eyeBlinkRight": 0.5}):
            Steered.state["bars"] = values
            expected = {name: f"{value:.4f}" for name, value in values.items()}
            until(page, "JSON.stringify(Object.fromEntries([...document.querySelectorAll('#bars .bar')]"
                        ".map(r => [r.dataset.name, r.dataset.value]))) === "
                        + json.dumps(json.dumps(expected, separators=(",", ":"))))
            assert bars(page) == expected
        assert page.text_content("#status") == "live"
        assert "ms" in page.text_content("#latency")


@pytest.mark.parametrize("rig", ["facs50", "ict52"])
def test_the_rig_is_drawn_and_its_mouth_opens_with_jawOpen(page, rig):
    # facs50 has no shape called jawOpen: its AU26 stands for it (the rig file's arkit hint)
    bucket = f"rig-{rig}"
    Steered.state[bucket] = {"jawOpen": 0.0}
    with Running(spec(bucket, rig=str(REPO / f"graphs/rigs/{rig}/rig.yaml"), jpeg_fps=0)) as run:
        page.goto(run.url)
        until(page, "v.rigReady && v.states >= 1", timeout=60_000)
        closed = rig_pixels(page)
        Steered.state[bucket] = {"jawOpen": 1.0}
        until(page, "v.last.values[0] === 1")
        opened = rig_pixels(page)
        if rig == "facs50":   # the page's own-name and alias lookup: AU26 moves, nothing else
            assert page.evaluate("() => window.facegraphPreview.hello.rig.alias.jawOpen") == ["AU26"]
    height, width = closed.shape[:2]
    face = np.any(np.abs(closed.astype(int) - BACKGROUND) > 12, axis=2)
    assert face.mean() > 0.15, "the 3D view is blank"
    assert closed.std() > 10
    diff = np.abs(opened.astype(int) - closed.astype(int)).sum(axis=2) > 30
    ys, xs = np.nonzero(diff)
    assert len(ys) > 200, "jawOpen 1 did not change the picture"
    rows = np.nonzero(face.any(axis=1))[0]
    top, bottom = rows.min(), rows.max()
    # the change is the mouth and chin: the lower part of the face, around its vertical centre line
    assert np.median(ys) > top + 0.55 * (bottom - top), (np.median(ys), top, bottom)
    assert abs(np.median(xs) - width / 2) < 0.1 * width
    upper = diff[top:top + (bottom - top) // 3].mean()
    lower = diff[top + 2 * (bottom - top) // 3:bottom].mean()
    assert lower > 10 * max(upper, 1e-4), (upper, lower)


def test_the_neutral_button_triggers_a_capture(page, tmp_path):
    """filter.calibrate's own OSC trigger: a click restarts its capture, which saves the neutral again."""
    Steered.state["neutral"] = {"jawOpen": 0.5}
    port = free_port()
    graph = spec("neutral", neutral_port=port, neutral_address="/facegraph/calibrate")
    graph["nodes"].insert(1, {"id": "cal", "type": "filter.calibrate", "inputs": {"in": "src.weights"},
                              "config": {"name": "me", "dir": str(tmp_path), "frames": 3, "osc_port": port}})
    graph["nodes"][2]["inputs"]["weights"] = "cal.out"
    saved = tmp_path / "me.json"
    with Running(graph) as run:
        wait_for(saved.exists, "the first capture (at start) was not saved")
        saved.unlink()
        page.goto(run.url)
        until(page, "v.hello !== null")
        assert page.is_visible("#neutral")
        page.click("#neutral")
        page.wait_for_selector("#reply[data-ok='true']")
        assert "neutral capture requested" in page.text_content("#reply")
        wait_for(saved.exists, "the click did not start a capture")
    assert json.loads(saved.read_text())["neutral"] == [0.5]


def linear_mapper(path: Path, outputs: list[str], regressor: str = Steered.regressor) -> str:
    """A mapper.linear file from jawOpen to `outputs` (each its copy)."""
    path.write_text(json.dumps({"inputs": ["jawOpen"], "outputs": outputs, "matrix": [[1.0]] * len(outputs),
                                "regressor": regressor}))
    return str(path)


def menu_graph(bucket: str, mappers: list[str], **preview) -> dict:
    """testing.steered -> mapper.linear (the first of `mappers`, a control port) -> sink.preview with the menu."""
    control = free_port()
    return {"version": 1, "mode": "live", "nodes": [
        {"id": "src", "type": "testing.steered", "config": {"bucket": bucket, "fps": 30}},
        {"id": "map", "type": "mapper.linear", "inputs": {"expression": "src.expression"},
         "config": {"path": mappers[0], "control_port": control}},
        {"id": "pv", "type": "sink.preview", "inputs": {"weights": "map.weights"},
         "config": {"mapper_node": "map", "mapper_port": control, "mappers": mappers, **preview}}]}


def test_the_mapper_menu_swaps_mappers_and_refuses_one_that_does_not_fit(page, tmp_path, cli):
    first, second = linear_mapper(tmp_path / "a.json", ["jaw"]), linear_mapper(tmp_path / "b.json", ["mouth"])
    other, broken = linear_mapper(tmp_path / "c.json", ["jaw"], "another.set"), tmp_path / "d.json"
    broken.write_text('{"inputs": ["jawOpen"], "outputs": ["jaw"]}')
    Steered.state["mapper"] = {"jawOpen": 0.5}
    with Running(menu_graph("mapper", [first, second, other, str(broken)])) as run:
        page.goto(run.url)
        until(page, "v.states >= 1")
        assert list(bars(page)) == ["jaw"]
        page.select_option("#mapper", "1")
        page.click("#load")
        page.wait_for_selector("#reply[data-ok='true']")
        assert page.text_content("#reply") == f"now mapping with {second}"
        until(page, "v.last.names[0] === 'mouth'")
        page.select_option("#mapper", "3")
        page.click("#load")
        page.wait_for_selector("#reply[data-ok='false']")
        refused = page.text_content("#reply")
        page.select_option("#mapper", "2")
        page.click("#load")
        page.wait_for_function(f"() => document.getElementById('reply').textContent.includes('another.set')")
        mismatch = page.text_content("#reply")
        assert list(bars(page)) == ["mouth"]   # both refusals kept the running mapper
    # the same one line as the command line gives for that file
    cli_graph = tmp_path / "g.yaml"
    cli_graph.write_text(json.dumps({"version": 1, "nodes": [
        {"id": "src", "type": "source.sine", "config": {"names": ["jawOpen"]}},
        {"id": "map", "type": "mapper.linear", "inputs": {"expression": "src.weights"}, "config": {"path": str(broken)}}]}))
    code, _, err = cli("validate", cli_graph)
    assert code == 1 and err.count("\n") == 1
    assert err.strip().endswith(f"config 'path': {broken}: missing 'matrix'")
    assert refused == f"kept the running mapper: {broken}: missing 'matrix'"
    assert mismatch == (f"kept the running mapper: {other}: input 'expression': type mismatch: expected "
                        "Expression[another.set], found Expression[test.set] (the stage 1 this node is wired after)")


def test_loading_a_mapper_of_another_rig_shows_that_rig(page, tmp_path):
    """The menu's mapper for ict52 turns the 3D view from facs50 to ict52 (with `mapper_rigs`), in every tab."""
    facs50, ict52 = (str(REPO / f"graphs/rigs/{name}/rig.yaml") for name in ("facs50", "ict52"))
    first = linear_mapper(tmp_path / "facs50.json", ["AU26"])
    second = linear_mapper(tmp_path / "ict52.json", ["jawOpen"])
    Steered.state["rigs"] = {"jawOpen": 0.6}
    graph = menu_graph("rigs", [first, second], rig=facs50, mapper_rigs=[facs50, ict52], jpeg_fps=0)
    with Running(graph) as run:
        page.goto(run.url)
        until(page, "v.rigReady && v.states >= 1", timeout=60_000)
        assert page.text_content("#rig-name") == "facs50"
        before = rig_pixels(page)
        other = page.context.new_page()     # a second tab: it follows the switch too
        other.goto(run.url)
        until(other, "v.rigReady", timeout=60_000)
        page.select_option("#mapper", "1")
        page.click("#load")
        page.wait_for_selector("#reply[data-ok='true']")
        until(page, "v.rigReady && v.rigName === 'ict52' && v.last.names[0] === 'jawOpen'", timeout=60_000)
        assert page.text_content("#rig-name") == "ict52"
        after = rig_pixels(page)
        until(other, "v.rigReady && v.rigName === 'ict52'", timeout=60_000)
        assert page.evaluate("() => window.facegraphPreview.hello.rig.name") == "facs50"   # the first hello
        # a tab opened now starts with the rig that is shown
        late = page.context.new_page()
        late.goto(run.url)
        until(late, "v.rigReady && v.rigName === 'ict52'", timeout=60_000)
    face_before = np.any(np.abs(before.astype(int) - BACKGROUND) > 12, axis=2)
    face_after = np.any(np.abs(after.astype(int) - BACKGROUND) > 12, axis=2)
    assert face_before.mean() > 0.15 and face_after.mean() > 0.15, "a 3D view is blank"
    assert (face_before != face_after).mean() > 0.02, "the view did not change to another face"


def test_a_sine_graphs_bars_equal_its_packets(page):
    """source.sine with freq 0 holds each channel at 0.5 + 0.5 sin(i pi/4): the bars show exactly those."""
    from facegraph.engine.graph import build_graph
    from facegraph.plugins.sources.sine import SineSource

    names = ["jawOpen", "mouthSmileLeft", "eyeBlinkLeft", "browInnerUp", "cheekPuff"]
    graph = {"version": 1, "mode": "live", "nodes": [
        {"id": "src", "type": "source.sine", "config": {"names": names, "fps": 30, "freq": 0}},
        {"id": "pv", "type": "sink.preview", "inputs": {"weights": "src.weights"}}]}
    sent = SineSource("probe", build_graph(graph).nodes["src"].config).clean_value(0)
    with Running(graph) as run:
        page.goto(run.url)
        until(page, "v.states >= 2")
        assert bars(page) == {name: f"{round(float(v), 4):.4f}" for name, v in zip(names, sent)}
        assert page.text_content("#fps") != "–"


class PreviewGraph(testing.Running):
    """`facegraph preview GRAPH --calibration NAME` in the background (engine/testing.py's Running): the graph with
    the preview inserted as the command inserts it, a short routine (two poses, brief holds) on the page."""

    def __init__(self, graph: dict, name: str):
        from facegraph.engine.graph import build_graph
        from facegraph.engine.spec import spec_from_dict
        from facegraph.plugins.preview.insert import PreviewOptions, insert_preview

        spec = spec_from_dict(graph)
        preview = insert_preview(spec, build_graph(spec, extra_types=[Performer]), PreviewOptions(calibration=name))
        preview.config.update(calibration_poses=["jaw open", "smile"], calibration_countdown=0.8,
                              calibration_hold=1.0, jpeg_fps=2)
        super().__init__(build_graph(spec, extra_types=[Performer]))
        node = self.runtime.graph.nodes[preview.id]
        wait_for(lambda: hasattr(node, "url") or not self.thread.is_alive(), "the preview never opened", 60)
        self.url = node.url


class Performer(Source):
    """A person in front of the camera: the facs50 rig's renderer drawing a varied face (rigs/people.py)
    making `Performer.pose` (rig weights; None: no face in the frame), `fps` frames a second, live."""

    type_name = "testing.performer"
    outputs = {"frame": Output(FRAME)}
    config_schema = Schema(fps=Field(float, 12.0))
    pose: ClassVar[list | None] = None

    def produce(self):
        from facegraph.plugins.rigs.people import PERFORMER_STREAM, varied_person
        from facegraph.plugins.rigs.render import Renderer
        from facegraph.plugins.rigs.rig import load_rig

        renderer = Renderer.for_rig(load_rig(REPO / "graphs/rigs/facs50/rig.yaml"), 256)
        person = varied_person(renderer.geometry, 0, 1.0, PERFORMER_STREAM)
        shapes = len(renderer.geometry.deltas)
        blank = np.full((256, 256, 3), 80, np.uint8)
        n, start = 0, time.monotonic()
        while self.ctx.sleep_until(start + n / self.config.fps):
            pose = Performer.pose
            if pose is None:
                frame = blank
            else:
                weights = np.asarray(pose if len(pose) else np.zeros(shapes), np.float32)
                frame = renderer.render_vertices(person.deformed(renderer.geometry, weights), colors=person.colors)
            yield self.packet(frame, n, time.monotonic(), captured=True)
            n += 1


def test_the_calibration_routine_prompts_repeats_a_faceless_pose_and_calibrates_the_mapper(page, tmp_path):
    """The page's routine, end to end: a performer (the test, reading the page's prompts) holds a neutral,
    shows no face for the smile's first hold (it is asked again), then each pose; the saved calibration
    is applied to the running mapper, whose output for the same frames changes."""
    from facegraph.plugins.mappers.mapper_files import load_onnx_mapper

    model = str(REPO / "graphs/rigs/facs50/mapper.onnx")
    graph = {"version": 1, "mode": "live", "nodes": [
        {"id": "cam", "type": "testing.performer"},
        {"id": "mesh", "type": "landmarks.facemesh", "inputs": {"frame": "cam.frame"},
         "config": {"max_faces": 1, "mirror": True}},
        {"id": "expr", "type": "regressor.appearance", "inputs": {"frame": "cam.frame", "landmarks": "mesh.landmarks"},
         "config": {"pose": False, "frames": 5, "dir": str(tmp_path)}},
        {"id": "rig", "type": "mapper.mlp", "inputs": {"expression": "expr.expression"}, "config": {"model": model}}]}
    Performer.pose = []
    with PreviewGraph(graph, "me") as run:
        page.goto(run.url)
        until(page, "v.hello !== null && v.states > 0", timeout=60_000)
        assert page.is_visible("#calibrate")
        page.click("#calibrate")
        page.wait_for_selector("#reply[data-ok='true']")
        seen, repeated, before = set(), False, None
        shot = os.environ.get("FACEGRAPH_ROUTINE_SCREENSHOT")   # docs/calibration.md's picture, when asked
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            routine = page.evaluate("() => window.facegraphPreview.routine || null")
            if routine is None:
                continue
            if routine["phase"] in ("done", "failed", "cancelled"):
                break
            seen.add((routine["name"], routine["phase"]))
            repeated |= "once more" in routine["message"]
            if routine["name"] == "neutral":
                Performer.pose = []
            elif routine["name"] == "smile" and routine["attempt"] == 0:
                Performer.pose = None          # out of the picture: the hold sees no face
            else:
                Performer.pose = routine["pose"]
            if routine["name"] == "smile" and routine["attempt"] == 1 and routine["phase"] == "hold":
                before = bars(page)            # the uncalibrated mapper on the smile the performer keeps holding
            if shot and routine["phase"] == "hold" and routine["name"] == "jaw open":
                page.screenshot(path=shot)
                shot = None
            time.sleep(0.05)
        assert routine["phase"] == "done", routine
        assert {("neutral", "countdown"), ("jaw open", "hold"), ("smile", "hold")} <= seen
        assert repeated, "the faceless smile was not asked again"
        assert page.text_content("#routine-prompt") == ""
        assert "saved" in page.text_content("#routine-message")
        page.wait_for_selector("#reply[data-ok='true']:has-text('calibrated')")
        saved = json.loads((tmp_path / "me.mapper.json").read_text())
        assert [p["pose"] for p in saved["poses"]] == ["neutral", "jaw open", "smile"]
        until(page, "v.last && v.last.calibration && v.last.calibration.outcome")
        states = page.evaluate("() => window.facegraphPreview.states")
        until(page, f"v.states > {states} + 5")             # the calibrated mapper's weights reach the page
        assert before is not None and before.keys() == bars(page).keys()
        # how much the bars move depends on what this performer's holds taught it (CI saw both); that the
        # running mapper now maps otherwise is checked on the node itself:
        node = run.runtime.graph.nodes["rig"]
        assert node.config.calibration == "me"
        held = run.runtime.graph.nodes["preview"]._session.routine.readings   # the performer's own readings
        plain = load_onnx_mapper(model)
        assert any(not np.allclose(node.mapping.run(x), plain.run(x), atol=1e-4) for r in held for x in r.frames)
