"""The .bpt reader (core.bpt): good files read exactly, every bad one refused with its line."""

import numpy as np
import pytest

from analytic_bump.core import bpt, tea_set

NET = np.arange(48, dtype=np.float64).reshape(4, 4, 3) / 7.0


def good_text(count=2):
    lines = [str(count)]
    for k in range(count):
        lines.append("3 3")
        lines += [f"{x} {y} {z}" for x, y, z in (NET + k).reshape(16, 3).tolist()]
    return "\n".join(lines) + "\n"


def test_reads_patches_row_by_row():
    P = bpt.parse(good_text(2))
    assert P.shape == (2, 4, 4, 3)
    assert np.array_equal(P[0], NET) and np.array_equal(P[1], NET + 1)  # P[i][j] on line 4 i + j


def test_separators_blank_lines_and_round_trip():
    text = good_text(1).replace(" ", "\t", 5).replace("3\t3", "3 3")
    text = text.replace("\n", "\n\n", 3)
    assert np.array_equal(bpt.parse(text)[0], NET)
    assert np.array_equal(bpt.parse(good_text(1).replace(" ", ", ")), bpt.parse(good_text(1)))
    teacup = tea_set.raw_patches("TEACUP")
    assert np.array_equal(bpt.parse(bpt.format_patches(teacup)), teacup)


@pytest.mark.parametrize("text,message", [
    ("", "empty"),
    ("\n  \n", "empty"),
    ("two\n", "line 1: expected the patch count"),
    ("0\n", "line 1: expected the patch count"),
    ("-3\n", "line 1: expected the patch count"),
    ("1 2\n", "line 1: expected the patch count"),
])
def test_bad_heads_are_refused(text, message):
    with pytest.raises(bpt.BptError, match=message):
        bpt.parse(text)


def _replace_line(text, n, new):
    lines = text.split("\n")
    lines[n - 1] = new
    return "\n".join(lines)


def test_other_degrees_are_refused_with_their_line():
    text = _replace_line(good_text(2), 19, "2 3")  # the second patch's degrees
    with pytest.raises(bpt.BptError, match=r"line 19: patch 2 of 2 has degrees '2 3'; only bicubic"):
        bpt.parse(text)
    with pytest.raises(bpt.BptError, match=r"line 2: patch 1 of 1 has degrees '3'"):
        bpt.parse(_replace_line(good_text(1), 2, "3"))


def test_truncated_files_are_refused():
    lines = good_text(2).split("\n")
    with pytest.raises(bpt.BptError, match=r"ends after 5 of the 16 control points of patch 2 of 2 \(line 24"):
        bpt.parse("\n".join(lines[:24]))
    with pytest.raises(bpt.BptError, match="ends before patch 2 of 2"):
        bpt.parse("\n".join(lines[:18]))
    with pytest.raises(bpt.BptError, match="ends before patch 1 of 3"):
        bpt.parse("3\n")


@pytest.mark.parametrize("word", ["nan", "NaN", "inf", "-inf", "1e999"])
def test_non_finite_coordinates_are_refused(word):
    text = _replace_line(good_text(1), 7, f"0 {word} 1")
    with pytest.raises(bpt.BptError, match=f"line 7: coordinate '{word}' is not a finite number"):
        bpt.parse(text)


def test_malformed_points_and_trailing_data_are_refused():
    with pytest.raises(bpt.BptError, match=r"line 4: expected a control point 'x y z'"):
        bpt.parse(_replace_line(good_text(1), 4, "1 2"))
    with pytest.raises(bpt.BptError, match=r"line 5: 'x' is not a number"):
        bpt.parse(_replace_line(good_text(1), 5, "1 x 2"))
    with pytest.raises(bpt.BptError, match=r"line 19: more data after the 1 patches"):
        bpt.parse(good_text(1) + "3 3\n")
    assert issubclass(bpt.BptError, ValueError)
