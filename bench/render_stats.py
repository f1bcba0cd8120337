"""What a render reports about itself, read back from the image it wrote.

Blender's ``render_stats`` handler is not called for ``bpy.ops.render.render`` in background mode
(measured on 4.5 and 5.2: never), so the figures come from the image's metadata instead: with
``render.use_stamp_memory`` on (metadata only; nothing is burnt into the pixels unless
``use_stamp`` is set), a PNG carries ``Memory`` -- the render's peak memory as the engine reported
it (Cycles: whole MiB, e.g. '50M') -- and Cycles adds per view layer ``cycles.<layer>.
synchronization_time`` (scene sync: BVH, dicing, shaders), ``render_time`` and ``total_time``.
"""

from __future__ import annotations

import re
import struct
import zlib

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def enable(scene) -> None:
    """Have every render of ``scene`` write its peak memory into the image's metadata."""
    scene.render.use_stamp_memory = True
    scene.render.use_stamp_render_time = True


def png_text(path: str) -> dict:
    """The text chunks (tEXt, zTXt, iTXt) of a PNG file as {key: value}."""
    with open(path, "rb") as fh:
        data = fh.read()
    if not data.startswith(PNG_SIGNATURE):
        raise ValueError(f"{path} is not a PNG file")
    out, i = {}, len(PNG_SIGNATURE)
    while i + 8 <= len(data):
        (length,) = struct.unpack(">I", data[i:i + 4])
        kind, body = data[i + 4:i + 8], data[i + 8:i + 8 + length]
        i += 12 + length
        if kind == b"tEXt":
            key, _, value = body.partition(b"\0")
            out[key.decode("latin-1")] = value.decode("latin-1")
        elif kind == b"zTXt":
            key, _, rest = body.partition(b"\0")
            out[key.decode("latin-1")] = zlib.decompress(rest[1:]).decode("latin-1")
        elif kind == b"iTXt":
            key, _, rest = body.partition(b"\0")
            compressed, rest = rest[0], rest[2:]
            _lang, _, rest = rest.partition(b"\0")
            _tkey, _, text = rest.partition(b"\0")
            out[key.decode("latin-1")] = (zlib.decompress(text) if compressed else text).decode("utf-8")
        elif kind == b"IEND":
            break
    return out


def mebibytes(text: str | None) -> float | None:
    """'50M' / '1.25M' / '2G' (Blender's memory stamps) in MiB; None if absent or unreadable."""
    if not text:
        return None
    m = re.search(r"([0-9]+(?:\.[0-9]+)?)\s*([KMG])", text)
    if m is None:
        return None
    return float(m.group(1)) * {"K": 1 / 1024, "M": 1.0, "G": 1024.0}[m.group(2)]


def seconds(text: str | None) -> float | None:
    """'00:01.68' or '01:02:03.45' (Blender's time stamps) in seconds; None if unreadable."""
    if not text:
        return None
    try:
        parts = [float(p) for p in text.strip().split(":")]
    except ValueError:
        return None
    total = 0.0
    for p in parts:
        total = total * 60 + p
    return total


def read(path: str) -> dict:
    """{'peak_mib', 'sync_s', 'engine_render_s'} of the render written to ``path`` (PNG);
    a figure the render did not report is None."""
    meta = png_text(path)
    sync = next((v for k, v in meta.items() if k.startswith("cycles.") and k.endswith(".synchronization_time")), None)
    rend = next((v for k, v in meta.items() if k.startswith("cycles.") and k.endswith(".render_time")), None)
    return {"peak_mib": mebibytes(meta.get("Memory")), "sync_s": seconds(sync), "engine_render_s": seconds(rend)}
