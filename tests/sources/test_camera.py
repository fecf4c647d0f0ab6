"""source.camera. This machine has no /dev/video* and cannot load kernel modules (no v4l2loopback),
so the capture path is exercised with `backend: any` on a video file written by the test; the
missing-device path is tested against the real /dev namespace."""

import logging
import os
import sys

import cv2
import numpy as np
import pytest

from facegraph.plugins.sources.camera import list_devices

from tests.support.video import frame_level, write_video


def camera(device, **config):
    return [{"id": "cam", "type": "source.camera", "config": {"device": device, **config}}]


def one_line_error(cli, write_graph, device, **config):
    extra = "".join(f", {k}: {v}" for k, v in config.items())
    graph = write_graph(f"""
        version: 1
        nodes:
          - {{id: cam, type: source.camera, config: {{device: {device!r}{extra}}}}}
          - {{id: out, type: sink.null, inputs: {{in: cam.frame}}}}
        """)
    code, _, err = cli("run", graph)
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1 and "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("device", [7, "/dev/video7"])
def test_missing_device_is_one_line_listing_existing_devices(cli, write_graph, device):
    if os.path.exists("/dev/video7"):
        pytest.skip("this machine has a /dev/video7")
    line = one_line_error(cli, write_graph, device)
    assert "no camera /dev/video7" in line and "devices found:" in line and "'cam'" in line
    listed = list_devices()
    assert (", ".join(listed) if listed else "none") in line


def test_bad_fourcc_is_a_validation_error(cli, write_graph):
    graph = write_graph("""
        version: 1
        nodes:
          - {id: cam, type: source.camera, config: {fourcc: MJPEG}}
          - {id: out, type: sink.null, inputs: {in: cam.frame}}
        """)
    code, _, err = cli("validate", graph)
    assert code == 1 and "config 'fourcc'" in err


def test_capture_path_delivers_bgr_frames_and_logs_granted_mode(tmp_path, caplog):
    path = write_video(tmp_path / "cam.avi", 30, size=(64, 48))
    with caplog.at_level(logging.INFO, logger="facegraph"):
        running = Running(camera(str(path), backend="any", width=64, height=48, fourcc="MJPG"), "cam.frame")
        running.wait_for(lambda: len(running.packets) >= 10)
        assert running.stop().exit_code == 0
    packets = running.packets
    assert [p.seq for p in packets[:10]] == list(range(10))
    assert [frame_level(p.value) for p in packets[:10]] == list(range(10))
    assert packets[0].value.shape == (48, 64, 3) and packets[0].value.dtype == np.uint8
    granted = [r.getMessage() for r in caplog.records if "granted" in r.getMessage()]
    assert granted and "granted 64x48 @ 25 fps MJPG" in granted[0]


def test_device_vanishing_mid_run_is_retried_and_resumes(tmp_path, caplog):
    path = write_video(tmp_path / "cam.avi", 30)
    caplog.set_level(logging.DEBUG, logger="facegraph")
    running = Running(camera(str(path), backend="any", retry_max=0.1), "cam.frame", capacity=1, ms=20)
    running.wait_for(lambda: len(running.packets) >= 1)
    os.rename(path, tmp_path / "unplugged.avi")  # the open capture keeps reading to its end, then loses it

    def failed_attempts():
        return sum("reopen attempt" in r.getMessage() for r in caplog.records)

    running.wait_for(lambda: failed_attempts() >= 3)
    before = len(running.packets)
    os.rename(tmp_path / "unplugged.avi", path)  # plugged back in
    running.wait_for(lambda: len(running.packets) >= before + 5)
    assert running.stop().exit_code == 0
    seqs = [p.seq for p in running.packets]
    assert seqs == list(range(len(seqs)))  # the graph stayed up, seq kept counting
    assert frame_level(running.packets[before].value) == 0  # the stream restarted from the device
    messages = [r.getMessage() for r in caplog.records]
    assert sum("stopped delivering frames" in m for m in messages) == 1  # logged once for the outage
    assert sum("is back after" in m for m in messages) == 1


# --- the OS decides the backend (camera_backends.plan), tested for every platform value ------------

from facegraph.plugins.sources import camera as camera_module  # noqa: E402
from facegraph.plugins.sources import camera_backends  # noqa: E402
from facegraph.plugins.sources.camera_backends import BackendError, plan, probe  # noqa: E402
from facegraph.engine.testing import Running


@pytest.mark.parametrize("platform, backend, api, must_exist", [
    ("linux", "v4l2", cv2.CAP_V4L2, "/dev/video2"),
    ("win32", "dshow", cv2.CAP_DSHOW, None),
    ("cygwin", "dshow", cv2.CAP_DSHOW, None),
    ("darwin", "avfoundation", cv2.CAP_AVFOUNDATION, None),
    ("freebsd14", "any", cv2.CAP_ANY, None),
])
def test_an_index_opens_through_the_os_backend_and_only_linux_checks_dev(platform, backend, api, must_exist):
    p = plan(2, "auto", platform)
    assert (p.target, p.backend, p.api, p.must_exist) == (2, backend, api, must_exist)


@pytest.mark.parametrize("platform", ["linux", "win32", "darwin"])
def test_backend_any_with_an_index_checks_dev_only_on_linux(platform):
    p = plan(0, "any", platform)
    assert p.api == cv2.CAP_ANY and p.target == 0
    assert p.must_exist == ("/dev/video0" if platform == "linux" else None)


def test_explicit_backends_and_paths():
    assert plan(1, "msmf", "win32").api == cv2.CAP_MSMF
    assert plan("/dev/video3", "auto", "linux") == camera_backends.Plan("/dev/video3", "v4l2", cv2.CAP_V4L2,
                                                                        "/dev/video3")
    assert plan("take.avi", "auto", "win32").api == cv2.CAP_ANY
    assert plan("take.avi", "auto", "win32").must_exist == "take.avi"
    assert plan("rtsp://host/cam", "auto", "linux").must_exist is None
    with pytest.raises(BackendError, match="exists only on win32/cygwin, not on darwin; use auto .here: avfoundation"):
        plan(0, "dshow", "darwin")
    with pytest.raises(BackendError, match="exists only on linux"):
        plan(0, "v4l2", "win32")


class RecordingCapture:
    """cv2.VideoCapture that records what it was asked to open and reads a video file instead."""

    calls: list = []
    real = cv2.VideoCapture   # camera_module.cv2 is the cv2 module: keep the real class before patching

    def __init__(self, path):
        self.path = path

    def __call__(self, target, api):
        RecordingCapture.calls.append((target, api))
        return RecordingCapture.real(str(self.path), cv2.CAP_ANY)


@pytest.mark.parametrize("platform, api", [("win32", cv2.CAP_DSHOW), ("darwin", cv2.CAP_AVFOUNDATION)])
def test_index_on_windows_and_macos_runs_the_capture_path_without_dev(tmp_path, monkeypatch, platform, api):
    """Device 0 on another OS: no /dev/video0 needed, the OS's backend asked for, frames delivered."""
    path = write_video(tmp_path / "cam.avi", 12, size=(64, 48))
    monkeypatch.setattr(sys, "platform", platform)
    RecordingCapture.calls = []
    monkeypatch.setattr(camera_module.cv2, "VideoCapture", RecordingCapture(path))
    running = Running(camera(0), "cam.frame")
    running.wait_for(lambda: len(running.packets) >= 5)
    assert running.stop().exit_code == 0
    assert RecordingCapture.calls[0] == (0, api)
    assert [frame_level(p.value) for p in running.packets[:5]] == list(range(5))


def test_no_camera_at_an_index_on_windows_is_one_line(cli, write_graph, monkeypatch):
    class Closed:
        def __init__(self, *args):
            pass

        def isOpened(self):
            return False

        def release(self):
            pass

    monkeypatch.setattr(sys, "platform", "win32")
    monkeypatch.setattr(camera_module.cv2, "VideoCapture", Closed)
    line = one_line_error(cli, write_graph, 3)
    assert "node 'cam'" in line and "cannot open camera 3 with backend dshow" in line
    assert "facegraph devices" in line


def test_default_backend_reads_a_video_file_through_the_same_capture_path(tmp_path):
    path = write_video(tmp_path / "cam.avi", 12, size=(64, 48))
    running = Running(camera(str(path)), "cam.frame")   # backend auto: a path -> OpenCV chooses
    running.wait_for(lambda: len(running.packets) >= 5)
    assert running.stop().exit_code == 0
    assert [frame_level(p.value) for p in running.packets[:5]] == list(range(5))


def test_a_backend_of_another_os_is_one_line(cli, write_graph):
    line = one_line_error(cli, write_graph, 0, backend="avfoundation")
    assert "config 'backend'" in line and "exists only on darwin" in line and "use auto (here: v4l2)" in line


def test_probe_lists_the_indices_that_deliver_a_frame(tmp_path):
    path = write_video(tmp_path / "cam.avi", 3, size=(32, 24))
    opened = []

    def opener(index, api):
        opened.append((index, api))
        return cv2.VideoCapture(str(path) if index == 1 else str(tmp_path / "missing.avi"), cv2.CAP_ANY)

    assert probe(3, "win32", opener) == ["1 (32x24, dshow)"]
    assert opened == [(0, cv2.CAP_DSHOW), (1, cv2.CAP_DSHOW), (2, cv2.CAP_DSHOW)]


def test_devices_command(cli, monkeypatch):
    monkeypatch.setattr(camera_backends, "list_devices", lambda: ["/dev/video0 (Integrated Camera)"])
    assert cli("devices") == (0, "/dev/video0 (Integrated Camera)\n", "")
    monkeypatch.setattr(camera_backends, "list_devices", lambda: [])
    code, out, err = cli("devices")
    assert (code, out) == (1, "") and err == "facegraph: no cameras found (no /dev/video* on this machine)\n"
    monkeypatch.setattr(sys, "platform", "darwin")
    monkeypatch.setattr(camera_backends, "probe", lambda count: [f"0 (1280x720, avfoundation)"] if count == 5 else [])
    assert cli("devices") == (0, "0 (1280x720, avfoundation)\n", "")
    code, _, err = cli("devices", "--probe", "2")
    assert code == 1 and "no camera opened at indices 0..1" in err
    code, _, err = cli("devices", "--probe", "0")
    assert code == 1 and "--probe: expected a count >= 1" in err
