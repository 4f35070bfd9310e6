"""Heading/rudder logs as CSV files: the one place degrees become radians.

Schema (one header row, comma separated, one sample per row)::

    time_s                       required, strictly increasing, seconds
    heading_deg | heading_rad    required, compass heading; may be wrapped to
                                 [0, 360) — it is unwrapped on reading
    rudder_deg  | rudder_rad     required, measured rudder angle
    rudder_cmd_deg | _rad        optional, commanded rudder
    heading_set_deg | _rad       optional, heading set-point

Other columns are ignored. Empty lines and lines starting with ``#`` are
skipped. Every problem raises :class:`~workbench.errors.LogFormatError`
naming the column and the line (1-based, as an editor shows it).
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path

import numpy as np

from .errors import LogFormatError
from .records import Log

#: Fewest samples any identifier can work with (four parameters, an intercept
#: and the observer's start-up transient need far more than this).
MIN_SAMPLES = 200

_REQUIRED = ("heading", "rudder")
_OPTIONAL = ("rudder_cmd", "heading_set")


def _open_text(source) -> tuple[str, str]:
    """(text, name) from a path, bytes or a str that holds CSV text."""
    if isinstance(source, (bytes, bytearray)):
        try:
            return bytes(source).decode("utf-8-sig"), "<upload>"
        except UnicodeDecodeError as exc:
            raise LogFormatError(f"file is not UTF-8 text (byte {exc.start}): is it really a CSV?") from None
    if isinstance(source, os.PathLike) or (isinstance(source, str) and "\n" not in source):
        path = Path(source)
        try:
            return path.read_text(encoding="utf-8-sig"), str(path)
        except FileNotFoundError:
            raise LogFormatError(f"{path}: no such file") from None
        except UnicodeDecodeError:
            raise LogFormatError(f"{path}: not UTF-8 text: is it really a CSV?") from None
    return str(source), "<text>"


def _column(header: list[str], base: str, name: str, required: bool):
    """Index and scale to radians of ``base_deg`` / ``base_rad``."""
    found = [(h, i) for i, h in enumerate(header) if h in (f"{base}_deg", f"{base}_rad")]
    if len(found) > 1:
        raise LogFormatError(f"{name}: both {base}_deg and {base}_rad are present; keep one")
    if not found:
        if required:
            raise LogFormatError(
                f"{name}: missing column {base}_deg (or {base}_rad); header is: {', '.join(header)}"
            )
        return None, None
    h, i = found[0]
    return i, (np.pi / 180.0 if h.endswith("_deg") else 1.0)


def read_log_csv(source, *, min_samples: int = MIN_SAMPLES) -> Log:
    """Read and validate a log; headings are unwrapped, angles converted to rad.

    Parameters
    ----------
    source : path, bytes (an upload) or CSV text
    min_samples : fewest data rows accepted
    """
    text, name = _open_text(source)
    rows, lines = [], []
    for lineno, row in enumerate(csv.reader(io.StringIO(text)), start=1):
        if not row or not "".join(row).strip() or row[0].lstrip().startswith("#"):
            continue
        rows.append([c.strip() for c in row])
        lines.append(lineno)
    if not rows:
        raise LogFormatError(f"{name}: file is empty")
    header = [h.lower() for h in rows[0]]
    if "time_s" not in header:
        raise LogFormatError(f"{name}: missing column time_s; header is: {', '.join(rows[0])}")
    cols = {"time": (header.index("time_s"), 1.0)}
    for base in _REQUIRED + _OPTIONAL:
        idx, scale = _column(header, base, name, base in _REQUIRED)
        if idx is not None:
            cols[base] = (idx, scale)
    if "speed_mps" in header:
        cols["speed"] = (header.index("speed_mps"), 1.0)
    data, data_lines = rows[1:], lines[1:]
    if len(data) < min_samples:
        raise LogFormatError(f"{name}: {len(data)} data rows; at least {min_samples} are needed")

    arrays = {}
    for key, (idx, scale) in cols.items():
        values = np.empty(len(data))
        for k, row in enumerate(data):
            cell = row[idx] if idx < len(row) else ""
            try:
                values[k] = float(cell)
            except ValueError:
                what = "is empty" if cell == "" else f"is not a number: {cell!r}"
                raise LogFormatError(f"{name}: line {data_lines[k]}, column {header[idx]} {what}") from None
            if not np.isfinite(values[k]):
                raise LogFormatError(f"{name}: line {data_lines[k]}, column {header[idx]} is {cell!r}")
        arrays[key] = values * scale

    t = arrays["time"]
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        k = bad[0] + 1
        raise LogFormatError(
            f"{name}: line {data_lines[k]}: time_s {t[k]:g} does not increase (previous {t[k - 1]:g})"
        )
    dt = float(np.median(steps))
    gap = np.flatnonzero(steps > 5 * dt)
    if gap.size:
        k = gap[0] + 1
        raise LogFormatError(
            f"{name}: line {data_lines[k]}: gap of {steps[k - 1]:g} s in time_s (median step {dt:g} s); "
            "split the log at the gap"
        )
    meta = {"source": name}
    heading = np.unwrap(arrays["heading"])
    if np.ptp(steps) > 1e-6 * dt:
        # Identifiers assume a uniform grid; small logger jitter is resampled away.
        grid = t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt)) + 1)
        resample = lambda a: np.interp(grid, t, a)  # noqa: E731
        heading = resample(heading)
        arrays = {k: resample(v) for k, v in arrays.items()}
        t = grid
        meta["resampled_dt_s"] = dt
    return Log(
        t=t, heading=heading, rudder=arrays["rudder"],
        rudder_cmd=arrays.get("rudder_cmd"), heading_set=arrays.get("heading_set"), meta=meta,
        speed=arrays.get("speed"),
    )


def write_log_csv(log: Log, target, *, wrap_heading: bool = False) -> None:
    """Write ``log`` in degrees (``time_s, heading_deg, rudder_deg[, rudder_cmd_deg, heading_set_deg]``).

    ``target`` is a path or a text buffer. ``wrap_heading`` writes compass
    headings in [0, 360) as a gyro compass would.
    """
    heading = np.rad2deg(log.heading)
    if wrap_heading:
        heading = np.mod(heading, 360.0)
    columns = {"time_s": log.t, "heading_deg": heading, "rudder_deg": np.rad2deg(log.rudder)}
    if log.rudder_cmd is not None:
        columns["rudder_cmd_deg"] = np.rad2deg(log.rudder_cmd)
    if log.heading_set is not None and np.all(np.isfinite(log.heading_set)):
        columns["heading_set_deg"] = np.rad2deg(log.heading_set)
    table = np.column_stack(list(columns.values()))
    header = ",".join(columns)
    if isinstance(target, (str, os.PathLike)):
        with open(target, "w", newline="") as fh:
            np.savetxt(fh, table, delimiter=",", header=header, comments="", fmt="%.12g")
    else:
        np.savetxt(target, table, delimiter=",", header=header, comments="", fmt="%.12g")


def log_to_csv_bytes(log: Log, *, wrap_heading: bool = False) -> bytes:
    """The CSV file of ``log`` as bytes (for downloads)."""
    buf = io.StringIO()
    write_log_csv(log, buf, wrap_heading=wrap_heading)
    return buf.getvalue().encode()
