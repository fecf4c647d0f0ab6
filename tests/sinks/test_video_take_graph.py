"""graphs/video_to_csv.yaml: a video of the sample portrait -> a Live Link Face take, via the real CLI."""

import pytest

from tests.conftest import run_facegraph
from tests.fakes.livelink_csv import LLF_HEADER, read_like_epic
from tests.support import REPO
from tests.support.face import on_canvas, portrait, write_clip



@pytest.mark.requires_model
def test_video_to_csv_take_has_one_row_per_frame_and_the_smile(tmp_path):
    image = portrait()
    frames = [on_canvas(image, (640, 480), (60 + 4 * i, -16 + 2 * i)) for i in range(6)]
    clip = write_clip(tmp_path / "clip.avi", frames)
    take = tmp_path / "clip_iPhone.csv"
    done = run_facegraph("run", REPO / "graphs" / "video_to_csv.yaml", "--set", f"src.path={clip}",
                         "--set", f"take.path={take}", cwd=REPO)
    assert done.returncode == 0, done.stderr
    header, rows, _ = read_like_epic(take)
    assert ",".join(header) == LLF_HEADER and len(rows) == 6
    column = header.index("MouthSmileLeft")
    assert all(float(r[column]) > 0.2 for r in rows)  # the astronaut smiles
    assert all(float(r[header.index("TongueOut")]) == 0.0 for r in rows)  # MediaPipe has no tongueOut
