"""The numeric block of a CSV log: fast parsing with numpy, and naming the bad cell when it fails.

:func:`parse_numeric_block` hands every data row to one ``np.loadtxt`` call
(about ten times faster than converting cell by cell in Python). Only when
that call fails does the slow path run: a bisection with the same
``np.loadtxt`` call finds the first row it rejects (so both paths accept
exactly the same numbers), and that row's cells are checked one by one to
name the line and the column. Quoted cells (``"1.5"``) are unquoted with the
``csv`` module one line at a time, so a stray quote cannot swallow the rest
of the file.

Physical limits are checked here too, on whole columns at once; every
message names the line (1-based, as an editor shows it) and the column, and
quotes what it echoes from the file.
"""

from __future__ import annotations

import csv
import itertools
from dataclasses import dataclass

import numpy as np

from workbench.errors import LogFormatError, quoted

#: Largest |heading| accepted, deg: far beyond any voyage's turning, yet
#: small enough that unwrapping keeps its 1e-10 rad precision.
MAX_ABS_HEADING_DEG = 1.0e6
#: Largest |rudder| accepted, deg (a rudder stock turns at most a right angle).
MAX_ABS_RUDDER_DEG = 90.0
#: Largest |time_s| accepted, s: Unix time stamps pass, 1e300 does not.
MAX_ABS_TIME_S = 1.0e10
#: Median sample interval accepted, s.
DT_RANGE_S = (1.0e-4, 10.0)


@dataclass(frozen=True)
class Column:
    """One column the reader needs.

    Attributes
    ----------
    key : the :class:`~workbench.data.records.Log` field it fills (``time``, ``heading``, ...)
    name : its header cell, lower case (``heading_deg``)
    index : 0-based position in the row
    scale : factor to SI (π/180 for degrees)
    limit : largest magnitude accepted, SI
    """

    key: str
    name: str
    index: int
    scale: float
    limit: float


def parse_numeric_block(rows: list[str], line_numbers: list[int], columns: list[Column],
                        n_header: int, where: str) -> dict[str, np.ndarray]:
    """Values of ``columns`` in every data row, in SI, after the physical checks.

    Parameters
    ----------
    rows : the data lines (no header, comments or blank lines), without line ends
    line_numbers : the 1-based line number of each row in the file
    columns : what to read
    n_header : number of header cells (a row may not carry more non-empty cells)
    where : prefix of every message (the file's name)
    """
    if any(map(str.__contains__, rows, itertools.repeat('"'))):
        rows = _unquote(rows, line_numbers, columns, n_header, where)
        usecols = tuple(range(len(columns)))
    else:
        _check_row_widths(rows, line_numbers, n_header, where)
        usecols = tuple(c.index for c in columns)
    try:
        table = _load(rows, usecols)
    except ValueError:
        k = _first_rejected_row(rows, usecols)
        raise _bad_row(rows[k], line_numbers[k], columns, usecols, where) from None
    values = {}
    for j, col in enumerate(columns):
        raw = table[:, j]
        bad = np.flatnonzero(~np.isfinite(raw))
        if bad.size:
            k = int(bad[0])
            cell = _cell(rows[k], usecols[j])
            raise LogFormatError(f"{where}: line {line_numbers[k]}, column {col.name} is {quoted(cell)}, "
                                 "not a finite number")
        scaled = raw * col.scale
        over = np.flatnonzero(np.abs(scaled) > col.limit)
        if over.size:
            k = int(over[0])
            unit = "°" if col.name.endswith("_deg") else " rad" if col.name.endswith("_rad") else " s"
            raise LogFormatError(
                f"{where}: line {line_numbers[k]}, column {col.name} is {raw[k]:.6g}: beyond the physical "
                f"limit of ±{col.limit / col.scale:.6g}{unit}")
        values[col.key] = scaled
    return values


def check_time(t: np.ndarray, line_numbers: list[int], where: str) -> tuple[np.ndarray, float]:
    """(steps, median step) of ``time_s``, which must increase strictly at a sane, gap-free rate."""
    steps = np.diff(t)
    bad = np.flatnonzero(~(steps > 0))
    if bad.size:
        k = int(bad[0]) + 1
        raise LogFormatError(
            f"{where}: line {line_numbers[k]}: time_s {t[k]:.9g} does not increase (previous {t[k - 1]:.9g})")
    dt = float(np.median(steps))
    lo, hi = DT_RANGE_S
    if not lo <= dt <= hi:
        raise LogFormatError(
            f"{where}: lines {line_numbers[0]}–{line_numbers[-1]}: median time step {dt:.3g} s in column time_s "
            f"is outside {lo:g}–{hi:g} s (is time_s really in seconds?)")
    gap = np.flatnonzero(steps > 5 * dt)
    if gap.size:
        k = int(gap[0]) + 1
        raise LogFormatError(
            f"{where}: line {line_numbers[k]}: gap of {steps[k - 1]:.6g} s in time_s (median step {dt:.6g} s); "
            "split the log at the gap")
    return steps, dt


def _load(rows: list[str], usecols: tuple[int, ...]) -> np.ndarray:
    """The fast path: one C-level parse of the selected columns (raises ValueError on any bad cell)."""
    return np.loadtxt(rows, delimiter=",", usecols=usecols, dtype=np.float64, ndmin=2, comments=None,
                      quotechar=None)


def _first_rejected_row(rows: list[str], usecols: tuple[int, ...]) -> int:
    """Index of the first row :func:`_load` rejects, by bisection (about one more full parse)."""
    lo, hi = 0, len(rows)  # rows[:lo] parse; the first bad row is in rows[lo:hi]
    while hi - lo > 1:
        mid = (lo + hi) // 2
        try:
            _load(rows[lo:mid], usecols)
            lo = mid
        except ValueError:
            hi = mid
    return lo


def _cell(row: str, index: int) -> str:
    cells = row.split(",")
    return cells[index].strip() if index < len(cells) else ""


def _bad_row(row: str, line: int, columns: list[Column], usecols: tuple[int, ...], where: str) -> LogFormatError:
    """The error naming the first cell of ``row`` that :func:`_load` cannot read."""
    cells = row.split(",")
    for col, index in zip(columns, usecols):
        if index >= len(cells):
            return LogFormatError(f"{where}: line {line}, column {col.name} is missing "
                                  f"(the line has {len(cells)} cells)")
        cell = cells[index].strip()
        if cell == "":
            return LogFormatError(f"{where}: line {line}, column {col.name} is empty")
        try:
            _load([cell], (0,))
        except ValueError:
            return LogFormatError(f"{where}: line {line}, column {col.name} is not a number: {quoted(cell)}")
    return LogFormatError(f"{where}: line {line} cannot be read as numbers: {quoted(row, 60)}")


def _check_row_widths(rows: list[str], line_numbers: list[int], n_header: int, where: str) -> None:
    """Refuse a row with more non-empty cells than the header: its columns may be shifted."""
    limit = n_header - 1
    if max(map(str.count, rows, itertools.repeat(","))) <= limit:
        return
    for k, row in enumerate(rows):
        if row.count(",") > limit and row.split(",", n_header)[-1].strip(" \t,"):
            raise LogFormatError(f"{where}: line {line_numbers[k]} has {row.count(',') + 1} cells but the "
                                 f"header has {n_header}")


def _unquote(rows: list[str], line_numbers: list[int], columns: list[Column], n_header: int,
             where: str) -> list[str]:
    """Rows of only the needed cells, unquoted by ``csv`` one line at a time (the slow, rare path)."""
    out = []
    for row, line in zip(rows, line_numbers):
        try:
            cells = next(csv.reader([row], strict=True))
        except csv.Error as exc:
            raise LogFormatError(f"{where}: line {line} cannot be read as CSV ({exc})") from None
        if len(cells) > n_header and any(c.strip() for c in cells[n_header:]):
            raise LogFormatError(f"{where}: line {line} has {len(cells)} cells but the header has {n_header}")
        picked = []
        for col in columns:
            cell = cells[col.index].strip() if col.index < len(cells) else ""
            if "," in cell or '"' in cell:
                raise LogFormatError(f"{where}: line {line}, column {col.name} is not a number: {quoted(cell)}")
            if col.index >= len(cells):
                raise LogFormatError(f"{where}: line {line}, column {col.name} is missing "
                                     f"(the line has {len(cells)} cells)")
            picked.append(cell)
        out.append(",".join(picked))
    return out
