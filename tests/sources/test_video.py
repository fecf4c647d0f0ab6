"""source.video: frames, file timestamps, start/end, loop, realtime pacing, broken and missing files."""

import logging
import time
from pathlib import Path

import numpy as np
import pytest

from facegraph.engine.testing import Running, run_graph
from tests.support.video import frame_level, write_video


def video_nodes(path, **config):
    return [{"id": "src", "type": "source.video", "config": {"path": str(path), **config}}]


def test_reads_every_frame_bgr_with_file_timestamps(tmp_path):
    path = write_video(tmp_path / "clip.avi", 20, fps=25)
    run = run_graph(video_nodes(path), "src.frame")
    assert run.exit_code == 0
    assert [p.seq for p in run.packets] == list(range(20))
    assert [frame_level(p.value) for p in run.packets] == list(range(20))
    frame = run.packets[0].value
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and not frame.flags.writeable
    media = [p.t - run.packets[0].t for p in run.packets]
    np.testing.assert_allclose(media, np.arange(20) / 25, atol=1e-6)
    assert all(p.source == "src" for p in run.packets)


def test_bgr_channel_order(tmp_path):
    import cv2
    path = tmp_path / "red.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (32, 32))
    for _ in range(3):
        writer.write(np.tile(np.array([0, 0, 255], np.uint8), (32, 32, 1)))  # pure red, BGR
    writer.release()
    packets = run_graph(video_nodes(path), "src.frame").packets
    b, g, r = packets[0].value.reshape(-1, 3).mean(0)
    assert r > 200 and b < 40 and g < 40


def test_start_and_end_select_seconds_and_keep_file_frame_index(tmp_path):
    path = write_video(tmp_path / "clip.avi", 30, fps=25)
    packets = run_graph(video_nodes(path, start=0.2, end=0.6), "src.frame").packets
    assert [p.seq for p in packets] == list(range(5, 15))
    assert [frame_level(p.value) for p in packets] == list(range(5, 15))


def test_loop_keeps_seq_and_time_increasing(tmp_path):
    path = write_video(tmp_path / "clip.avi", 5, fps=25)
    running = Running(video_nodes(path, loop=True), "src.frame")
    running.wait_for(lambda: len(running.packets) >= 12)
    assert running.stop().exit_code == 0
    packets = running.packets[:12]
    assert [p.seq for p in packets] == list(range(12))
    assert [frame_level(p.value) for p in packets] == [i % 5 for i in range(12)]
    np.testing.assert_allclose([p.t - packets[0].t for p in packets], np.arange(12) / 25, atol=1e-6)


def test_realtime_paces_at_the_file_rate(tmp_path):
    path = write_video(tmp_path / "clip.avi", 10, fps=25)
    started = time.monotonic()
    run = run_graph(video_nodes(path, realtime=True), "src.frame")
    assert len(run.packets) == 10
    assert time.monotonic() - started >= 9 / 25  # 9 frame intervals cannot pass faster


def test_truncated_file_stops_cleanly_and_reports_frames_read(tmp_path, caplog):
    path = write_video(tmp_path / "clip.avi", 40, fps=25)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with caplog.at_level(logging.INFO, logger="facegraph"):
        run = run_graph(video_nodes(path), "src.frame")
    assert run.exit_code == 0
    assert 0 < len(run.packets) < 40
    assert [frame_level(p.value) for p in run.packets] == list(range(len(run.packets)))
    broke = [r.getMessage() for r in caplog.records if "stream broke" in r.getMessage()]
    assert broke and f"read {len(run.packets)} frames" in broke[0]


def test_corrupt_bytes_mid_file_never_crash(tmp_path):
    path = write_video(tmp_path / "clip.avi", 40, fps=25)
    data = bytearray(path.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 3000] = bytes((i * 7919) % 256 for i in range(3000))
    path.write_bytes(bytes(data))
    run = run_graph(video_nodes(path), "src.frame")
    assert run.exit_code == 0
    assert 0 < len(run.packets) <= 40
    assert all(p.value.shape == (48, 64, 3) for p in run.packets)


def video_to_null(write_graph, path) -> Path:
    """A graph file: source.video `src` reading `path` -> sink.null."""
    return write_graph(f"""
        version: 1
        nodes:
          - {{id: src, type: source.video, config: {{path: '{path}'}}}}
          - {{id: out, type: sink.null, inputs: {{in: src.frame}}}}
        """)


@pytest.mark.parametrize("make, expected", [
    (lambda d: d / "missing.mp4", "no such video file"),
    (lambda d: (d / "notes.mp4").write_text("not a video") and d / "notes.mp4", "cannot open"),
    (lambda d: d, "found a folder"),
])
def test_missing_or_unreadable_file_is_one_line_and_exit_1(tmp_path, write_graph, cli, make, expected):
    code, out, err = cli("run", video_to_null(write_graph, make(tmp_path)))
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0] and "'src'" in lines[0] and "Traceback" not in err


def test_truncated_mp4_without_index_is_a_start_error(tmp_path, write_graph, cli):
    path = write_video(tmp_path / "clip.mp4", 20, fourcc="mp4v")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    code, _, err = cli("run", video_to_null(write_graph, path))
    assert code == 1 and "cannot open" in err and len(err.strip().splitlines()) == 1


def test_end_before_start_is_a_validation_error(tmp_path):
    from facegraph.engine.errors import GraphError
    with pytest.raises(GraphError, match="'end'"):
        run_graph(video_nodes(tmp_path / "x.mp4", start=2.0, end=1.0), "src.frame")
