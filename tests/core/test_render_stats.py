"""Reading a render's own report (bench/render_stats.py, bpy-free) from a PNG written by hand
with the chunks Blender writes: tEXt (what Blender uses), zTXt and iTXt."""

import struct
import zlib

import pytest

from ...bench import render_stats


def _chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def _png(path, chunks):
    ihdr = struct.pack(">IIBBBBB", 1, 1, 8, 6, 0, 0, 0)
    data = render_stats.PNG_SIGNATURE + _chunk(b"IHDR", ihdr)
    data += b"".join(_chunk(k, b) for k, b in chunks)
    data += _chunk(b"IDAT", zlib.compress(b"\0\0\0\0\0")) + _chunk(b"IEND", b"")
    path.write_bytes(data)
    return str(path)


def test_reads_what_cycles_writes(tmp_path):
    path = _png(tmp_path / "r.png", [
        (b"tEXt", b"RenderTime\x0000:01.68"), (b"tEXt", b"Memory\x0050M"),  # as 5.2.4 wrote them
        (b"tEXt", b"cycles.ViewLayer.synchronization_time\x0000:01.19"),
        (b"tEXt", b"cycles.ViewLayer.render_time\x0001:02.48"),
        (b"zTXt", b"Note\x00\x00" + zlib.compress(b"packed")),
        (b"iTXt", b"Title\x00\x00\x00\x00\x00Teapot \xc3\xa9"),
    ])
    meta = render_stats.png_text(path)
    assert meta["Note"] == "packed" and meta["Title"] == "Teapot é"
    got = render_stats.read(path)
    assert got == {"peak_mib": 50.0, "sync_s": pytest.approx(1.19), "engine_render_s": pytest.approx(62.48)}


def test_missing_or_odd_figures_are_none(tmp_path):
    path = _png(tmp_path / "r.png", [(b"tEXt", b"Memory\x00lots")])
    assert render_stats.read(path) == {"peak_mib": None, "sync_s": None, "engine_render_s": None}
    assert render_stats.mebibytes("1.5G") == 1536.0 and render_stats.mebibytes("512K") == 0.5
    assert render_stats.seconds("01:00:01.5") == 3601.5 and render_stats.seconds("x:1") is None
    bad = tmp_path / "x.png"
    bad.write_bytes(b"not a png")
    with pytest.raises(ValueError):
        render_stats.png_text(str(bad))
