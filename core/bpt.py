"""Bézier patch files (.bpt): the common text format, parsed without bpy.

The format: the first line holds the patch count; then, per patch, a line with its degrees in u
and v ("3 3") and (degree + 1)^2 lines of "x y z", row by row (P[i][j] on line 4 i + j of the
patch's points, i along u).  Numbers may be separated by spaces, tabs or commas; blank lines
are skipped (line numbers in messages count them).  Only bicubic patches are read; anything
else -- another degree, a truncated file, a coordinate that is not a finite number, an empty
file, data after the last declared patch -- is refused with a ``BptError`` naming the line.
"""

from __future__ import annotations

import math

import numpy as np

EXTENSION = ".bpt"
# Refused above this many patches: a mesh of a million patches would not be wanted from a text file.
MAX_PATCHES = 100_000


class BptError(ValueError):
    """A .bpt file that cannot be read; the message names the line (1-based)."""


def _numbers(text: str) -> list[str]:
    return text.replace(",", " ").split()


def parse(text: str) -> np.ndarray:
    """The control nets of a .bpt file's text, (K, 4, 4, 3) float64 in the file's order."""
    lines = [(n, ln) for n, ln in enumerate(text.splitlines(), start=1) if ln.strip()]
    if not lines:
        raise BptError("the file is empty: a .bpt file starts with its patch count")
    at = iter(lines)
    n, first = next(at)
    words = _numbers(first)
    try:
        count = int(words[0]) if len(words) == 1 else None
    except ValueError:
        count = None
    if count is None or count < 1:
        raise BptError(f"line {n}: expected the patch count (a positive whole number), got {first.strip()!r}")
    if count > MAX_PATCHES:
        raise BptError(f"line {n}: {count} patches, more than the {MAX_PATCHES} this importer reads")
    nets = np.empty((count, 16, 3))
    for k in range(count):
        where = f"patch {k + 1} of {count}"
        try:
            n, head = next(at)
        except StopIteration:
            raise BptError(f"the file ends before {where} (line {lines[-1][0]} is its last)") from None
        degrees = _numbers(head)
        if degrees != ["3", "3"]:
            raise BptError(f"line {n}: {where} has degrees {head.strip()!r}; only bicubic patches ('3 3') are read")
        for i in range(16):
            try:
                n, row = next(at)
            except StopIteration:
                raise BptError(f"the file ends after {i} of the 16 control points of {where} "
                               f"(line {lines[-1][0]} is its last)") from None
            words = _numbers(row)
            if len(words) != 3:
                raise BptError(f"line {n}: expected a control point 'x y z' of {where}, got {row.strip()!r}")
            for c, w in enumerate(words):
                try:
                    x = float(w)
                except ValueError:
                    raise BptError(f"line {n}: {w!r} is not a number ({where})") from None
                if not math.isfinite(x):
                    raise BptError(f"line {n}: coordinate {w!r} is not a finite number ({where})")
                nets[k, i, c] = x
    rest = next(at, None)
    if rest is not None:
        raise BptError(f"line {rest[0]}: more data after the {count} patches the first line declares")
    return nets.reshape(count, 4, 4, 3)


def format_patches(patches) -> str:
    """The .bpt text of control nets (K, 4, 4, 3): ``parse``'s inverse (repr-exact floats)."""
    P = np.asarray(patches, dtype=np.float64).reshape(-1, 16, 3)
    out = [str(len(P))]
    for net in P:
        out.append("3 3")
        out.extend(" ".join(repr(float(x)) for x in p) for p in net)
    return "\n".join(out) + "\n"
