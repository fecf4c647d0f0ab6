"""Decompression bombs: an image whose header declares too many pixels is refused before decoding."""

from __future__ import annotations

import struct

import cv2
import msgpack
import numpy as np
import pytest

from facegraph.engine.testing import run_graph
from facegraph.plugins.image_size import check_declared_size, declared_size
from facegraph.plugins.wire import WireError, decode_message


def jpeg(width: int, height: int) -> bytes:
    ok, data = cv2.imencode(".jpg", np.full((height, width, 3), 128, np.uint8), [cv2.IMWRITE_JPEG_QUALITY, 50])
    assert ok
    return data.tobytes()


def bomb(width: int = 20000, height: int = 20000) -> bytes:
    """A small real JPEG whose frame header is rewritten to declare width x height."""
    data = bytearray(jpeg(16, 16))
    i = 2
    while data[i + 1] not in (0xC0, 0xC2):
        i += 2 + struct.unpack(">H", data[i + 2:i + 4])[0]
    data[i + 5:i + 9] = struct.pack(">HH", height, width)
    return bytes(data)


def test_the_declared_size_is_read_from_jpeg_and_png_headers():
    assert declared_size(jpeg(64, 48)) == (64, 48)
    ok, png = cv2.imencode(".png", np.zeros((30, 70, 3), np.uint8))
    assert declared_size(png.tobytes()) == (70, 30)
    assert declared_size(bomb()) == (20000, 20000) and len(bomb()) < 1000
    assert declared_size(b"not an image") is None and declared_size(b"\xff\xd8\xff") is None
    with pytest.raises(ValueError, match="declares 20000x20000 pixels"):
        check_declared_size(bomb(), 64 * 1024 * 1024, "x.jpg")
    check_declared_size(jpeg(64, 48), 64 * 48, "fits")          # exactly at the limit passes


def test_a_jpeg_bomb_over_zeromq_is_a_wire_error():
    data = msgpack.packb({"v": 1, "kind": "packet", "seq": 1, "t": 0.0, "source": "s", "type": "Frame",
                          "payload": {"jpeg": bomb()}}, use_bin_type=True)
    with pytest.raises(WireError, match="JPEG frame declares 20000x20000"):
        decode_message(data)


def test_an_image_folder_skips_a_bomb_with_one_counted_error(tmp_path):
    (tmp_path / "a.jpg").write_bytes(jpeg(32, 32))
    (tmp_path / "b.jpg").write_bytes(bomb())
    (tmp_path / "c.jpg").write_bytes(jpeg(40, 20))
    result = run_graph([{"id": "src", "type": "source.image", "config": {"path": str(tmp_path)}}], "src.frame")
    frames = [p.value.shape for p in result.packets]
    assert result.exit_code == 0 and frames == [(32, 32, 3), (20, 40, 3)]
    assert result.stats.nodes["src"].errors == 1
