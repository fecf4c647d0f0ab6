"""A FIFO named where a file belongs is refused at once: a video path, a rig's weights, a batch input."""

from __future__ import annotations

import os

import pytest

pytestmark = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")


def test_a_fifo_as_a_video_path_is_one_line(cli, write_graph, tmp_path):
    os.mkfifo(tmp_path / "take.mp4")
    graph = write_graph(f"""
        version: 1
        nodes:
          - {{id: src, type: source.video, config: {{path: {tmp_path / 'take.mp4'}}}}}
          - {{id: out, type: sink.null, inputs: {{in: src.frame}}}}
        """)
    code, _, err = cli("run", graph)
    assert code != 0 and "expected a video file, found a device, FIFO or socket" in err


def test_a_fifo_as_rig_render_weights_is_one_line(cli, tmp_path):
    from tests.support import FACS50

    os.mkfifo(tmp_path / "w.json")
    code, _, err = cli("rig", "render", FACS50, "--weights", tmp_path / "w.json", "-o", tmp_path / "x.png")
    assert code != 0 and "w.json: cannot read: not a regular file" in err


def test_a_fifo_among_batch_inputs_is_one_line(tmp_path):
    from facegraph.engine.batch.plan import find_inputs
    from facegraph.engine.errors import FacegraphError

    (tmp_path / "a.mp4").write_bytes(b"")
    os.mkfifo(tmp_path / "b.mp4")
    with pytest.raises(FacegraphError, match="b.mp4 is a device, FIFO or socket, not a file"):
        find_inputs([str(tmp_path / "*.mp4")])
