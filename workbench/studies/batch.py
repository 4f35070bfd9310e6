"""Many logs, one table: the Nomoto model (article Eq. 1; method.md §2–§7) of every log of a fleet.

Each log is identified on its own, exactly as a single ``identify`` does
(:func:`identify_log` is that single identification), in this process or as
Dask tasks (:mod:`workbench.studies.cluster`). The result of each log is the
dict a single ``identify --json`` prints, ``log.path`` naming its file; a log
that cannot be identified gives ``{"log": {"path": ...}, "error": "<one
line>"}`` instead, and the others go on. :func:`table_rows` reduces the
results to one row per log — file, structure chosen, K, T1, T2, T3 and the
first-order T = T1 + T2 − T3 with their 95 % intervals, held-out heading fit
%, number of warnings, runtime — which :func:`format_table` prints and
:func:`write_csv` writes.

On a remote scheduler the file is read here and its bytes go to the task,
so workers need no view of this machine's file system; they read them as
the file would be read (same checks, same messages naming the path). The
bytes of every log are then held here until the run ends.
"""

from __future__ import annotations

import csv
import glob
import os
import stat
import time
import warnings
from pathlib import Path

from workbench.errors import WorkbenchError, one_line, shown_name

#: The parameters a row shows, each with its 95 % interval.
ROW_PARAMETERS = ("K", "T1", "T2", "T3", "T")
#: Only the second-order structure has T2 and T3 of its own.
_SECOND_ORDER_ONLY = ("T2", "T3")
#: Files a folder contributes.
LOG_SUFFIX = ".csv"
#: Distinct numerical warnings of one fit kept in its result (a degenerate log can raise hundreds).
MAX_NUMERIC_WARNINGS = 5


def expand_logs(arguments) -> tuple[list[str], bool]:
    """(log paths, whether this is a batch) from files, folders and glob patterns.

    A folder gives its ``*.csv`` files (sorted, not recursive); a pattern the
    shell did not expand gives its matches (sorted); anything else is taken as
    a file name, so a missing file fails in its own row with the reader's
    message. One argument naming one file (or nothing that exists) is not a
    batch: ``identify`` then prints today's single result.
    """
    arguments = [str(a) for a in arguments]
    paths: list[str] = []
    batch = len(arguments) != 1
    for arg in arguments:
        if os.path.isdir(arg):
            found = sorted(str(p) for p in Path(arg).iterdir() if p.suffix.lower() == LOG_SUFFIX and p.is_file())
            if not found and len(arguments) == 1:
                raise WorkbenchError(f"{one_line(arg, 120)}: is a directory, not a CSV log, and holds no "
                                     f"{LOG_SUFFIX} files to identify")
            paths += found
            batch = True
            continue
        matches = sorted(glob.glob(arg)) if glob.has_magic(arg) and not os.path.exists(arg) else []
        if matches:
            paths += [m for m in matches if not os.path.isdir(m)]
            batch = True
        else:
            paths.append(arg)
    return paths, batch


def _bytes_of(path: str):
    """The file's bytes when it is a plain readable file of acceptable size, else None (the
    task then reads the path itself and fails with the reader's own message)."""
    from workbench.data.logio import MAX_LOG_BYTES

    try:
        info = os.stat(path)
        if not stat.S_ISREG(info.st_mode) or info.st_size > MAX_LOG_BYTES:
            return None
        with open(path, "rb") as fh:
            return fh.read()
    except (OSError, ValueError):
        return None


def identify_log(path, method: str, options, *, data=None, check=None) -> dict:
    """The single identification of the log at ``path``: the dict ``identify --json`` prints.

    ``data``: the file's bytes, already read (else the path is read); ``check(n_samples,
    train_fraction)``: refuses a training split that leaves too little (the command line's).
    Raises what reading or identifying raises.
    """
    from workbench import identification
    from workbench.data.logio import read_log_csv

    # A Path, never a str: a str holding a line break would be read as CSV text.
    log = read_log_csv(Path(path) if data is None else data, name=str(path))
    if check is not None:
        check(len(log), options.train_fraction)
    # numpy's warnings on a fit that succeeded belong with the result's own, not loose on stderr.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = identification.identify(log, method, options)
    texts = list(dict.fromkeys(f"{w.category.__name__}: {w.message}" for w in caught))[:MAX_NUMERIC_WARNINGS]
    if texts:
        from workbench.identification.assembly import finish
        from workbench.identification.result import Findings

        result = finish(result, Findings(warnings=tuple(one_line(f"numerical warning during the fit ({text})")
                                                        for text in texts)))
    out = result.to_dict()
    out["log"] = {"path": str(path), "samples": len(log), "dt_s": log.dt, **log.meta}
    return out


def identify_row(path: str, method: str, options, data=None, check=None) -> dict:
    """:func:`identify_log`, or the one-line error of a log that fails: a Dask task (never raises
    for a bad log; a bug's message says so)."""
    started = time.perf_counter()
    try:
        return identify_log(path, method, options, data=data, check=check)
    except WorkbenchError as exc:
        message = one_line(exc)
    except MemoryError:
        message = "out of memory: try a shorter log"
    except Exception as exc:  # noqa: BLE001 - one bad log must not end the batch
        message = one_line(f"internal error, please report it: {type(exc).__name__}: {exc}")
    return {"log": {"path": str(path)}, "error": message, "runtime_s": time.perf_counter() - started}


def identify_logs(paths, method: str, options, *, runner=None, progress=None, check=None) -> list[dict]:
    """One result dict per path, in the order given (see the module docstring).

    runner : :func:`workbench.studies.cluster.runner`'s object (default: in this process)
    progress : ``progress(done, total)`` after each log
    """
    from workbench.studies.cluster import InProcess

    runner = InProcess() if runner is None else runner
    ship = getattr(runner, "ships_files", False)
    items = [(str(p), method, options, _bytes_of(str(p)) if ship else None, check) for p in paths]

    def lost(item, exc):  # the task itself failed (a worker lost more often than the scheduler allows)
        return {"log": {"path": item[0]}, "error": one_line(f"the task failed: {type(exc).__name__}: {exc}"),
                "runtime_s": None}

    return runner.map(identify_row, items, progress=progress, on_error=lost)


def table_rows(results) -> list[dict]:
    """One flat row per result: ``file``, ``structure``, each parameter with ``_lo`` / ``_hi``
    (95 %), ``fit_percent`` (held-out heading), ``warnings`` (how many), ``runtime_s``, ``error``."""
    rows = []
    for res in results:
        row = {"file": res["log"]["path"], "structure": res.get("structure")}
        ci = res.get("ci95") or {}
        for name in ROW_PARAMETERS:
            absent = res.get("structure") != "second-order" and name in _SECOND_ORDER_ONLY
            interval = ci.get(name) or (None, None)
            row[name] = None if absent else res.get(name)
            row[f"{name}_lo"], row[f"{name}_hi"] = (None, None) if absent else tuple(interval)
        row["fit_percent"] = (res.get("metrics") or {}).get("heading_fit_percent")
        row["warnings"] = None if "error" in res else len(res.get("warnings") or ())
        row["runtime_s"] = res.get("runtime_s")
        row["error"] = res.get("error")
        rows.append(row)
    return rows


def columns() -> list[str]:
    """The table's columns, in order (the CSV header)."""
    cols = ["file", "structure"]
    for name in ROW_PARAMETERS:
        cols += [name, f"{name}_lo", f"{name}_hi"]
    return cols + ["fit_percent", "warnings", "runtime_s", "error"]


def write_csv(results, path) -> None:
    """The table as CSV: full precision (``repr``), empty cells for what a row does not have."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns())
        for row in table_rows(results):
            writer.writerow(["" if row[c] is None else repr(row[c]) if isinstance(row[c], float) else row[c]
                             for c in columns()])


def _cell(value, lo, hi) -> str:
    if value is None:
        return "—"
    interval = f" [{lo:.4g}, {hi:.4g}]" if lo is not None and hi is not None else ""
    return f"{value:.4g}{interval}"


def format_table(results) -> str:
    """The table for a terminal: one line per log, value [95 % interval] per parameter."""
    rows = table_rows(results)
    units = {"K": "1/s", "T1": "s", "T2": "s", "T3": "s", "T": "s"}
    header = ["file", "structure"] + [f"{n} {units[n]} [95 %]" for n in ROW_PARAMETERS] + ["fit %", "warn", "time s"]
    lines = []
    for row in rows:
        name = shown_name(row["file"])
        if row["error"] is not None:  # the reader's message names the file first: the row already does
            message = row["error"].removeprefix(f"{name}: ")
            lines.append([name, "error: " + message])
            continue
        lines.append([name, row["structure"] or "—"]
                     + [_cell(row[n], row[f"{n}_lo"], row[f"{n}_hi"]) for n in ROW_PARAMETERS]
                     + ["—" if row["fit_percent"] is None else f"{row['fit_percent']:.1f}", str(row["warnings"]),
                        "—" if row["runtime_s"] is None else f"{row['runtime_s']:.2f}"])
    full = [cells for cells in lines if len(cells) == len(header)]
    widths = [max(len(c[i]) for c in [header] + full) for i in range(len(header))]
    widths[0] = max(widths[0], *(len(c[0]) for c in lines)) if lines else widths[0]
    out = ["  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip()]
    for cells in lines:
        out.append("  ".join(c.ljust(w) for c, w in zip(cells, widths)).rstrip() if len(cells) == len(header)
                   else f"{cells[0].ljust(widths[0])}  {cells[1]}")
    failed = sum(r["error"] is not None for r in rows)
    out.append(f"{len(rows) - failed} of {len(rows)} logs identified" + (f", {failed} failed" if failed else ""))
    return "\n".join(out)
