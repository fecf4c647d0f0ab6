"""source.image: file / folder / glob, natural order, repeat, undecodable files, no match."""

import cv2
import numpy as np
import pytest

from facegraph.engine.errors import GraphError
from facegraph.engine.testing import Running, run_graph



def write_png(path, level, gray=False):
    image = np.full((12, 16) if gray else (12, 16, 3), level, np.uint8)
    assert cv2.imwrite(str(path), image)
    return path


def image_nodes(path, **config):
    return [{"id": "src", "type": "source.image", "config": {"path": str(path), **config}}]


def levels(packets):
    return [int(p.value[0, 0, 0]) for p in packets]


def test_folder_in_natural_order_skipping_non_images(tmp_path):
    for name, level in [("frame10.png", 30), ("frame2.png", 20), ("frame1.png", 10)]:
        write_png(tmp_path / name, level)
    (tmp_path / "notes.txt").write_text("not an image")
    run = run_graph(image_nodes(tmp_path), "src.frame")
    assert run.exit_code == 0 and run.stats.nodes["src"].errors == 0
    assert levels(run.packets) == [10, 20, 30]
    assert [p.seq for p in run.packets] == [0, 1, 2]
    assert run.packets[0].value.shape == (12, 16, 3) and run.packets[0].value.dtype == np.uint8


def test_glob_and_grayscale_become_three_channel_bgr(tmp_path):
    write_png(tmp_path / "a.png", 50, gray=True)
    write_png(tmp_path / "b.png", 60)
    write_png(tmp_path / "c.jpg", 70)
    packets = run_graph(image_nodes(tmp_path / "*.png"), "src.frame").packets
    assert levels(packets) == [50, 60]
    assert all(p.value.shape == (12, 16, 3) for p in packets)


def test_repeat_emits_a_still_n_times(tmp_path):
    path = write_png(tmp_path / "still.png", 99)
    packets = run_graph(image_nodes(path, repeat=4), "src.frame").packets
    assert levels(packets) == [99] * 4 and [p.seq for p in packets] == [0, 1, 2, 3]


def test_repeat_zero_runs_until_stopped(tmp_path):
    path = write_png(tmp_path / "still.png", 5)
    running = Running(image_nodes(path, repeat=0, fps=200), "src.frame", mode="live")
    running.wait_for(lambda: len(running.packets) >= 5)
    assert running.stop().exit_code == 0


def test_undecodable_file_is_skipped_and_counted(tmp_path, caplog):
    write_png(tmp_path / "1.png", 10)
    (tmp_path / "2.png").write_bytes(b"\x89PNG garbage")
    write_png(tmp_path / "3.png", 30)
    run = run_graph(image_nodes(tmp_path), "src.frame")
    assert run.exit_code == 0
    assert levels(run.packets) == [10, 30]
    assert run.stats.nodes["src"].errors == 1
    assert any("2.png" in r.getMessage() for r in caplog.records)


def test_nothing_decodable_is_exit_1(tmp_path):
    (tmp_path / "bad.png").write_bytes(b"nope")
    run = run_graph(image_nodes(tmp_path), "src.frame")
    assert run.exit_code == 1 and "could be decoded" in run.message and run.packets == []


@pytest.mark.parametrize("pattern", ["missing.png", "*.png", "emptydir"])
def test_path_matching_nothing_is_a_validation_error(tmp_path, pattern):
    (tmp_path / "emptydir").mkdir()
    with pytest.raises(GraphError, match="config 'path'"):
        run_graph(image_nodes(tmp_path / pattern), "src.frame")
