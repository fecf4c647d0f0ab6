"""Decompression bombs: an image whose header declares too many pixels is refused before decoding."""

from __future__ import annotations

import struct

import cv2
import msgpack
import numpy as np
import pytest

from facegraph.engine.testing import run_graph
from facegraph.plugins.sources.image_size import check_declared_size, declared_size
from facegraph.plugins.net.wire import WireError, decode_message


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


def _big_app1_jpeg_bomb() -> bytes:
    """A 30000x30000 frame header behind a 64 KB APP1 segment (past where the old check looked)."""
    data = bomb(30000, 30000)
    app1 = b"\xff\xe1" + struct.pack(">H", 65535) + b"\0" * 65533
    return data[:2] + app1 + data[2:]


def _webp_lossless(width: int, height: int) -> bytes:
    bits = (width - 1) | ((height - 1) << 14)
    payload = b"\x2f" + struct.pack("<I", bits) + b"\0" * 16
    return b"RIFF" + struct.pack("<I", 4 + 8 + len(payload)) + b"WEBP" + b"VP8L" + struct.pack("<I", len(payload)) + payload


def _tiff(width: int, height: int) -> bytes:
    entries = [(256, 4, 1, width), (257, 4, 1, height)]
    ifd = struct.pack("<H", len(entries)) + b"".join(struct.pack("<HHII", *e) for e in entries) + b"\0\0\0\0"
    return b"II*\x00" + struct.pack("<I", 8) + ifd


@pytest.mark.parametrize("data, size", [
    (_big_app1_jpeg_bomb(), (30000, 30000)),
    (_webp_lossless(16383, 16383), (16383, 16383)),
    (_tiff(16000, 16000), (16000, 16000)),
    (b"BM" + b"\0" * 16 + struct.pack("<ii", 20000, -20000) + b"\0" * 8, (20000, 20000)),
    (b"GIF89a" + struct.pack("<HH", 40000, 40000) + b"\0" * 20, (40000, 40000)),
    (b"P6\n# a comment\n30000 30000\n255\n", (30000, 30000)),
])
def test_every_accepted_formats_header_is_read_before_decoding(tmp_path, data, size):
    assert declared_size(data) == size
    path = tmp_path / "bomb"
    path.write_bytes(data)
    from facegraph.plugins.sources.image import read_image

    with pytest.raises(ValueError, match=f"declares {size[0]}x{size[1]} pixels"):
        read_image(str(path))


def test_real_webp_tiff_and_bmp_sizes_are_read_as_opencv_writes_them():
    image = np.zeros((30, 70, 3), np.uint8)
    for ext in (".webp", ".tiff", ".bmp", ".ppm"):
        ok, data = cv2.imencode(ext, image)
        assert ok and declared_size(data.tobytes()) == (70, 30), ext
    ok, lossless = cv2.imencode(".webp", image, [cv2.IMWRITE_WEBP_QUALITY, 101])
    assert declared_size(lossless.tobytes()) == (70, 30)


def test_formats_whose_size_is_not_read_are_refused_not_decoded_blind():
    ok, data = cv2.imencode(".jp2", np.zeros((8, 8, 3), np.uint8))
    if ok:
        with pytest.raises(ValueError, match="JPEG 2000 images are not read"):
            check_declared_size(data.tobytes(), 1 << 20, "x.jp2")
    with pytest.raises(ValueError, match="Radiance HDR images are not read"):
        check_declared_size(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n", 1 << 20, "x.hdr")
