"""mobile_ik.files.rows: targets and starts files a new user writes by hand (issue 30, item 6).

Each case was an internal error or a wrong message before: a ``.npy`` header declaring
10¹² × 3 values was a ``MemoryError``, a row ``7;0;1`` was "has no rows", a cell ``7_0`` was
read as 70 (Python's ``float`` accepts digit separators).
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mobile_ik.files import rows

from .conftest import EXAMPLES
from .test_files import refused

FIG2 = EXAMPLES / "paper_fig2.toml"
XYZ = ("x", "y", "z")


def _npy_bytes(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, array)
    return buffer.getvalue()


def _batch_line(capsys: Any, targets: Path) -> str:
    return refused(capsys, "batch", str(FIG2), "--targets", str(targets), "--workers", "1")


def test_a_npy_header_declaring_a_huge_shape_is_refused_before_it_is_allocated(
    tmp_path: Path, capsys: Any
) -> None:
    data = _npy_bytes(np.zeros((4, 3)))
    huge = tmp_path / "huge.npy"
    huge.write_bytes(data.replace(b"(4, 3)", b"(1000000000000, 3)"))
    line = _batch_line(capsys, huge)
    assert f"{huge}: is cut short: its header declares shape 1000000000000×3" in line
    assert "24000000000000 bytes of data" in line


def test_a_npy_cut_short_says_how_many_bytes_it_holds(tmp_path: Path, capsys: Any) -> None:
    data = _npy_bytes(np.zeros((4, 3)))
    cut = tmp_path / "cut.npy"
    cut.write_bytes(data[:-10])
    line = _batch_line(capsys, cut)
    assert line.endswith(
        f"{cut}: is cut short: its header declares shape 4×3 (96 bytes of data), the file holds 86"
    )
    cut.write_bytes(data[:30])  # inside the header
    assert f"{cut}: not a .npy array of numbers" in _batch_line(capsys, cut)
    cut.write_bytes(data)  # whole, it reads
    np.testing.assert_array_equal(rows.read_rows(cut, XYZ), np.zeros((4, 3)))


@pytest.mark.parametrize(
    ("text", "named"),
    [("7;0;1\n", "';'"), ("x;y;z\n7;0;1\n", "';'"), ("7\t0\t1\n", "tabs"), ("7 0 1\n0 0 1\n", "spaces")],
)
def test_a_row_with_another_separator_is_said_to_be_one(
    tmp_path: Path, capsys: Any, text: str, named: str
) -> None:
    path = tmp_path / "t.csv"
    path.write_text(text)
    line = _batch_line(capsys, path)
    assert f"{path}, key 'row 1'" in line and "has 1 column; needs 3 (x, y, z)" in line
    assert line.endswith(f"separated by commas (this row's are separated by {named})")
    assert "has no rows" not in line


def test_a_header_of_other_width_is_a_row_and_one_number_is_not_a_separator_slip(
    tmp_path: Path, capsys: Any
) -> None:
    path = tmp_path / "t.csv"
    path.write_text("x,y\n0,0,1\n")
    assert f"{path}, key 'row 1', value 'x,y': has 2 columns; needs 3 (x, y, z)" in _batch_line(capsys, path)
    path.write_text("7\n")
    line = _batch_line(capsys, path)
    assert line.endswith("has 1 column; needs 3 (x, y, z)")


@pytest.mark.parametrize("cell", ["7_0", "1_000", "0_0.5"])
def test_a_cell_with_an_underscore_is_not_a_number(tmp_path: Path, capsys: Any, cell: str) -> None:
    path = tmp_path / "t.csv"
    path.write_text(f"0,0,1\n{cell},0,1\n")
    line = _batch_line(capsys, path)
    assert line.endswith(f"{path}, key 'row 2, column x', value '{cell}': must be a number")
    path.write_text("x,y,z\n70,0,1\n1e3,-0.5,+1\n")  # what a number is otherwise stays a number
    np.testing.assert_array_equal(rows.read_rows(path, XYZ), [[70, 0, 1], [1000, -0.5, 1]])
