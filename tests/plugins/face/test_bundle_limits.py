"""A model bundle (.task, a zip) is read within an inflated-size limit, however small the file."""

from __future__ import annotations

import io
import zipfile

import pytest

from facegraph.engine.errors import NodeError
from facegraph.plugins.face.mediapipe import bundle
def test_a_bundle_that_inflates_past_the_limit_is_one_line(tmp_path):
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("face_landmarks_detector.tflite", b"\0" * (bundle.MAX_BUNDLE_BYTES + 1))
    path = tmp_path / "bomb.task"
    path.write_bytes(buffer.getvalue())
    assert path.stat().st_size < 2 * 1024 * 1024
    with pytest.raises(NodeError, match="is not a readable .task bundle: inflates to .* over the"):
        bundle.member(str(path), bundle.LANDMARKS)
