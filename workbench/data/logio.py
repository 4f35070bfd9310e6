"""Heading/rudder logs as CSV files: the one place degrees become radians.

Schema (one header row, comma separated, one sample per row)::

    time_s                       required, strictly increasing, seconds
    heading_deg | heading_rad    required, compass heading; may be wrapped to
                                 [0, 360) — it is unwrapped on reading
    rudder_deg  | rudder_rad     required, measured rudder angle
    rudder_cmd_deg | _rad        optional, commanded rudder
    heading_set_deg | _rad       optional, heading set-point

Other columns are ignored. Empty lines and lines starting with ``#`` are
skipped, except the workbench's own metadata line (:mod:`workbench.data.logmeta`:
the recording's vessel, sensor and gear, which comes back in ``Log.meta``); line ends may be LF, CRLF or CR alone, whatever the source (a path,
an upload's bytes or text). Physically impossible values (|heading| > 1e6°,
|rudder| > 90°, a median time step outside 1e-4–10 s, |time_s| > 1e10 s)
are refused. Every problem raises :class:`~workbench.errors.LogFormatError`
naming the column and the line (1-based, as an editor shows it) and quoting,
cut short, whatever it echoes from the file; problems with the file itself
raise its subclass :class:`~workbench.errors.LogFileError`.
"""

from __future__ import annotations

import codecs
import csv
import os
import stat
from pathlib import Path

import numpy as np

from workbench.errors import LogFileError, LogFormatError, quoted, shown_name
from workbench.data.checks import uniform_step
from workbench.data.logtable import (MAX_ABS_HEADING_DEG, MAX_ABS_RUDDER_DEG, MAX_ABS_TIME_S, Column, check_time, parse_numeric_block)
from workbench.data.logmeta import is_metadata_line, metadata_line, read_metadata
from workbench.data.records import Log

#: Fewest samples any identifier can work with (four parameters, an intercept
#: and the observer's start-up transient need far more than this).
MIN_SAMPLES = 200
#: Largest upload the browser workbench accepts, bytes (about 2.7 h at 50 Hz).
UPLOAD_LIMIT_BYTES = 30 * 2**20
#: Largest file :func:`read_log_csv` reads by default, bytes (about 22 h at 50 Hz; reading
#: takes about five times the file size in memory).
MAX_LOG_BYTES = 256 * 2**20
#: Most header cells accepted: a log with more is not a heading/rudder log.
MAX_COLUMNS = 1000

_NUMBER_START = frozenset("0123456789+-.")
_REQUIRED = ("heading", "rudder")
_OPTIONAL = ("rudder_cmd", "heading_set")
MAX_ABS_SPEED_MPS = 100.0  # faster than any ship: a wrong column or unit
_LIMITS_DEG = {"heading": MAX_ABS_HEADING_DEG, "heading_set": MAX_ABS_HEADING_DEG,
               "rudder": MAX_ABS_RUDDER_DEG, "rudder_cmd": MAX_ABS_RUDDER_DEG}


def check_log_size(n_bytes: int, *, limit_bytes: int = UPLOAD_LIMIT_BYTES, name: str = "the log") -> None:
    """Refuse a log of ``n_bytes`` over ``limit_bytes`` before any of it is parsed.

    The app calls this with an upload's announced size; :func:`read_log_csv`
    calls it with a file's size and again with the bytes actually read.
    Raises :class:`~workbench.errors.LogFileError`.
    """
    if n_bytes > limit_bytes:
        raise LogFileError(f"{shown_name(name)} is {_size(n_bytes)}, over the {_size(limit_bytes)} limit")


def _size(n_bytes: int) -> str:
    return f"{n_bytes / 2**20:.3g} MB" if n_bytes >= 2**20 else f"{n_bytes} bytes"


def read_log_csv(source, *, min_samples: int = MIN_SAMPLES, max_bytes: int = MAX_LOG_BYTES,
                 name: str | None = None) -> Log:
    """Read and validate a log; headings are unwrapped, angles converted to rad.

    Parameters
    ----------
    source : path, bytes (an upload) or CSV text
    min_samples : fewest data rows accepted
    max_bytes : largest file or upload accepted (:data:`UPLOAD_LIMIT_BYTES` for uploads)
    name : what messages call the log (default: the path, ``<upload>`` or ``<text>``)
    """
    text, where = _read_source(source, max_bytes, name)
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    # A line that starts like a number holds data; only the others need a closer look.
    numbers = [i for i, line in enumerate(lines, start=1)
               if line[:1] in _NUMBER_START or (line.strip(" \t,") and not line.lstrip().startswith("#"))]
    if not numbers:
        raise LogFormatError(f"{where}: file is empty (no header line)")
    header_line = numbers[0]
    cells = _header_cells(lines[header_line - 1], header_line, where)
    header = [c.strip().lower() for c in cells]
    columns = [Column("time", "time_s", _find(header, cells, ("time_s",), header_line, where, True), 1.0,
                      MAX_ABS_TIME_S)]
    for base in _REQUIRED + _OPTIONAL:
        index = _find(header, cells, (f"{base}_deg", f"{base}_rad"), header_line, where, base in _REQUIRED)
        if index is not None:
            scale = np.pi / 180.0 if header[index].endswith("_deg") else 1.0
            columns.append(Column(base, header[index], index, scale, np.deg2rad(_LIMITS_DEG[base])))
    if "speed_mps" in header:
        # Optional: gives the nondimensional K' = K·L/U and T' = T·U/L and the speed drop.
        columns.append(Column("speed", "speed_mps", header.index("speed_mps"), 1.0, MAX_ABS_SPEED_MPS))
    data_lines = numbers[1:]
    if len(data_lines) < min_samples:
        held = f"lines {data_lines[0]}–{data_lines[-1]} hold data" if data_lines else \
            f"only the header, line {header_line}"
        raise LogFormatError(f"{where}: {len(data_lines)} data rows; at least {min_samples} are needed ({held})")
    # the file's own metadata: a comment line before the header or after the last row
    stated = [(i, line) for i, line in list(enumerate(lines[:header_line - 1], start=1))
              + list(enumerate(lines[data_lines[-1]:], start=data_lines[-1] + 1)) if is_metadata_line(line)]
    file_meta = read_metadata(stated[-1][1], stated[-1][0], where) if stated else {}
    if data_lines[-1] - data_lines[0] == len(data_lines) - 1:  # no comment or blank line among the data
        rows = lines[data_lines[0] - 1: data_lines[-1]]
    else:
        rows = [lines[i - 1] for i in data_lines]
    del lines
    arrays = parse_numeric_block(rows, data_lines, columns, len(cells), where)
    del rows

    t = arrays["time"]
    steps, dt = check_time(t, data_lines, where)
    meta = {**file_meta, "source": where}
    heading = np.unwrap(arrays["heading"])
    if uniform_step(t) is None:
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


def _read_source(source, max_bytes: int, name: str | None) -> tuple[str, str]:
    """(text, name for messages) from a path, bytes or a str that holds CSV text."""
    if isinstance(source, (bytes, bytearray, memoryview)):
        where = shown_name(name or "<upload>")
        check_log_size(len(source), limit_bytes=max_bytes, name=where)
        return _decode(bytes(source), where), where
    if isinstance(source, os.PathLike) or (isinstance(source, str) and not {"\n", "\r"} & set(source)):
        path = Path(source)
        where = shown_name(name or path)
        return _decode(_read_file(path, max_bytes, where), where), where
    text = str(source)
    where = shown_name(name or "<text>")
    check_log_size(len(text), limit_bytes=max_bytes, name=where)
    return text, where


def _read_file(path: Path, max_bytes: int, where: str) -> bytes:
    try:
        info = path.stat()
        if stat.S_ISDIR(info.st_mode):
            raise LogFileError(f"{where}: is a directory, not a CSV log")
        if stat.S_ISREG(info.st_mode):
            check_log_size(info.st_size, limit_bytes=max_bytes, name=where)
        with open(path, "rb") as fh:
            data = fh.read(max_bytes + 1)  # a device or pipe has no size to check beforehand
    except OSError as exc:
        raise LogFileError(f"{where}: cannot read it: {_os_reason(exc)}") from None
    except ValueError:  # pathlib refuses a name with a NUL character
        raise LogFileError(f"{where}: cannot read it: not a valid file name") from None
    if len(data) > max_bytes:
        raise LogFileError(f"{where} holds more than {_size(max_bytes)}, over the limit")
    return data


def _os_reason(exc: OSError) -> str:
    if isinstance(exc, FileNotFoundError):
        return "no such file"
    if isinstance(exc, PermissionError):
        return "permission denied"
    return (exc.strerror or type(exc).__name__).lower()


def _decode(data: bytes, where: str) -> str:
    """UTF-8 (with or without a byte-order mark), or UTF-16 when a byte-order mark says so."""
    encoding = "utf-16" if data[:2] in (codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE) else "utf-8-sig"
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as exc:
        before = data[: exc.start].replace(b"\r\n", b"\n").replace(b"\r", b"\n")
        line = before.count(b"\n") + 1
        raise LogFormatError(f"{where}: line {line}: not UTF-8 or UTF-16 text (byte {exc.start}); "
                             "is it really a CSV log?") from None


def _header_cells(line: str, number: int, where: str) -> list[str]:
    try:
        cells = next(csv.reader([line], strict=True))
    except csv.Error as exc:
        raise LogFormatError(f"{where}: line {number}: the header cannot be read as CSV ({exc})") from None
    if len(cells) > MAX_COLUMNS:
        raise LogFormatError(f"{where}: line {number}: the header has {len(cells)} cells; "
                             f"a log has at most {MAX_COLUMNS} columns")
    return cells


def _find(header: list[str], cells: list[str], names: tuple[str, ...], line: int, where: str,
          required: bool) -> int | None:
    """Index of the one header cell among ``names``, or None when absent and optional."""
    found = [i for i, h in enumerate(header) if h in names]
    if len(found) > 1:
        which = " and ".join(f"{header[i]} (column {i + 1})" for i in found[:3])
        raise LogFormatError(f"{where}: line {line}: the header has {which}; keep one")
    if found:
        return found[0]
    if not required:
        return None
    wanted = " (or ".join(names) + ")" * (len(names) - 1)
    raise LogFormatError(f"{where}: line {line}: missing column {wanted}; header is: {_header_text(cells)}")


def _header_text(cells: list[str]) -> str:
    shown = ", ".join(c.strip() if c.strip().isprintable() and len(c.strip()) <= 24 else quoted(c.strip(), 24)
                      for c in cells[:8])
    return shown + (f", … ({len(cells)} columns)" if len(cells) > 8 else "")


#: Rows formatted per ``%`` call (bounds the temporary tuple of Python floats).
_ROWS_PER_BLOCK = 20_000


def csv_columns(log: Log, *, wrap_heading: bool = False) -> dict:
    """The columns of the CSV file, in degrees, by header name (``time_s, heading_deg, rudder_deg[,
    rudder_cmd_deg, heading_set_deg]``); ``wrap_heading`` gives compass headings in [0, 360)."""
    heading = np.rad2deg(log.heading)
    if wrap_heading:
        heading = np.mod(heading, 360.0)
    columns = {"time_s": log.t, "heading_deg": heading, "rudder_deg": np.rad2deg(log.rudder)}
    if log.rudder_cmd is not None:
        columns["rudder_cmd_deg"] = np.rad2deg(log.rudder_cmd)
    if log.heading_set is not None and np.all(np.isfinite(log.heading_set)):
        columns["heading_set_deg"] = np.rad2deg(log.heading_set)
    return columns


def csv_blocks(log: Log, *, wrap_heading: bool = False, extra: dict | None = None):
    """The CSV file of ``log`` as blocks of bytes: the one writer (files and downloads), ``%.12g``,
    ending with the metadata line of :func:`~workbench.data.logmeta.metadata_line` when ``log.meta``
    states any of the recording's keys. ``extra``: more columns (name → one value per sample) after
    the log's own, e.g. the true states beside a simulated log (readers ignore unknown columns).

    A block of rows is formatted in C by one ``%`` (about twice as fast as
    ``np.savetxt``'s per-row Python loop, with the same text), read from the
    columns block by block: no second copy of the whole log, and no
    half-million small strings to fragment the heap of a long-running server.
    """
    columns = csv_columns(log, wrap_heading=wrap_heading)
    for name, values in (extra or {}).items():
        if name in columns or len(values) != len(log.t):
            raise ValueError(f"extra column {name!r}: a new name with one value per sample")
        columns[name] = values
    row = ",".join(["%.12g"] * len(columns)) + "\n"
    yield (",".join(columns) + "\n").encode()
    for start in range(0, len(log.t), _ROWS_PER_BLOCK):
        block = np.column_stack([np.asarray(c[start:start + _ROWS_PER_BLOCK], dtype=float)
                                 for c in columns.values()])
        yield ((row * len(block)) % tuple(block.ravel().tolist())).encode()
    stated = metadata_line(log.meta)
    if stated:
        yield stated.encode()


def log_to_csv_bytes(log: Log, *, wrap_heading: bool = False) -> bytes:
    """The CSV file of ``log`` as bytes (:func:`csv_blocks` joined)."""
    return b"".join(csv_blocks(log, wrap_heading=wrap_heading))


def write_log_csv(log: Log, target, *, wrap_heading: bool = False, extra: dict | None = None) -> None:
    """Write ``log`` as :func:`csv_blocks` formats it; ``target`` is a path or a text buffer."""
    if isinstance(target, (str, os.PathLike)):
        try:
            with open(target, "wb") as fh:
                for block in csv_blocks(log, wrap_heading=wrap_heading, extra=extra):
                    fh.write(block)
        except IsADirectoryError:
            raise LogFileError(f"{shown_name(target)}: is a directory; give a file name") from None
        except OSError as exc:
            raise LogFileError(f"{shown_name(target)}: cannot write it: {_os_reason(exc)}") from None
    else:
        for block in csv_blocks(log, wrap_heading=wrap_heading, extra=extra):
            target.write(block.decode())
