"""A batch of uploaded logs, identified as ``identify LOG [LOG ...]`` would: headless.

viser's upload button takes one file at a time, so a tab collects its
uploads in a :class:`BatchFiles` list (a ``.zip`` of CSV logs adds each of
its ``.csv`` members at once). :func:`identify_batch` runs
:func:`workbench.studies.batch.identify_row` on each, in order — the same
single identification, the same one-line error for a file that fails — and
:func:`table_markdown` / :func:`table_csv` give the table of
:func:`workbench.studies.batch.table_rows`: file, structure, K, T1, T2, T3,
T with 95 % intervals, fit %, warnings, runtime.
"""

from __future__ import annotations

import io
import tempfile
import threading
import zipfile
from pathlib import Path, PurePosixPath

from workbench.data.logio import UPLOAD_LIMIT_BYTES
from workbench.errors import one_line
from workbench.studies import batch
from workbench.app.state.text import escape_markdown

#: Logs a batch holds.
MAX_FILES = 200
#: Bytes a batch holds, all files together.
MAX_BATCH_BYTES = 4 * UPLOAD_LIMIT_BYTES


def normalised(content: bytes) -> bytes:
    """Universal newlines, as a file read from disk: CR-only and CRLF logs read like LF ones."""
    return content.replace(b"\r\n", b"\n").replace(b"\r", b"\n")


class BatchFiles:
    """The logs a tab has collected for a batch (thread-safe)."""

    def __init__(self):
        self.files: dict[str, bytes] = {}  # name → content, in upload order
        self.lock = threading.Lock()

    def __len__(self) -> int:
        with self.lock:
            return len(self.files)

    def items(self) -> list[tuple[str, bytes]]:
        with self.lock:
            return list(self.files.items())

    def clear(self) -> None:
        with self.lock:
            self.files.clear()

    def total_bytes(self) -> int:
        with self.lock:
            return sum(len(c) for c in self.files.values())

    def add(self, name: str, content: bytes) -> str:
        """Add one upload (a CSV log, or a zip of them); a Markdown line saying what happened."""
        shown = escape_markdown(name)
        if name.lower().endswith(".zip"):
            try:
                members = _zip_members(content)
            except ValueError as exc:
                return f"**{shown} not added:** {escape_markdown(exc)}"
            if not members:
                return f"**{shown} not added:** it holds no .csv files."
        else:
            members = [(name, content)]
        with self.lock:
            kept = {k: v for k, v in self.files.items() if k not in dict(members)}
            if len(kept) + len(members) > MAX_FILES:
                return f"**{shown} not added:** a batch holds at most {MAX_FILES} logs."
            if sum(map(len, kept.values())) + sum(len(c) for _, c in members) > MAX_BATCH_BYTES:
                return f"**{shown} not added:** a batch holds at most {MAX_BATCH_BYTES / 2**20:.0f} MB of logs."
            self.files = {**kept, **dict(members)}
            n = len(self.files)
        what = f"{len(members)} logs from {shown}" if len(members) > 1 or members[0][0] != name else shown
        return f"Added {what}; the batch holds **{n}** log(s)."


def _zip_members(content: bytes) -> list[tuple[str, bytes]]:
    """(name, bytes) of the ``.csv`` members of a zip, each within the upload limit (sizes checked
    before anything is inflated, then while reading, so a zip bomb costs nothing)."""
    try:
        archive = zipfile.ZipFile(io.BytesIO(content))
    except (zipfile.BadZipFile, OSError) as exc:
        raise ValueError(f"not a readable zip file ({exc})") from None
    out = []
    total = 0
    with archive:
        for info in archive.infolist():
            path = PurePosixPath(info.filename)
            if info.is_dir() or path.suffix.lower() != batch.LOG_SUFFIX or path.name.startswith("."):
                continue
            if info.file_size > UPLOAD_LIMIT_BYTES:
                raise ValueError(f"{path.name} is {info.file_size / 2**20:.0f} MB, over the "
                                 f"{UPLOAD_LIMIT_BYTES / 2**20:.0f} MB limit of one log")
            total += info.file_size
            if total > MAX_BATCH_BYTES:
                raise ValueError(f"its logs add up to over {MAX_BATCH_BYTES / 2**20:.0f} MB")
            try:
                with archive.open(info) as fh:
                    data = fh.read(UPLOAD_LIMIT_BYTES + 1)
            except (zipfile.BadZipFile, NotImplementedError, RuntimeError, OSError) as exc:
                raise ValueError(f"cannot read {path.name} in it ({one_line(exc, 120)})") from None
            if len(data) > UPLOAD_LIMIT_BYTES:
                raise ValueError(f"{path.name} inflates past the limit of one log")
            out.append((str(path), data))
    return out


def identify_batch(files, method: str, options, progress=None, cancelled=lambda: False) -> list[dict]:
    """One result dict per (name, bytes), as :func:`workbench.studies.batch.identify_logs` gives for files."""
    results = []
    for k, (name, content) in enumerate(files):
        if cancelled():
            break
        if progress is not None:
            progress(k, len(files), name)
        results.append(batch.identify_row(name, method, options, data=normalised(content)))
    return results


def _cell(value, lo=None, hi=None) -> str:
    if value is None:
        return "—"
    return f"{value:.4g}" + (f" [{lo:.3g}, {hi:.3g}]" if lo is not None and hi is not None else "")


def table_markdown(results) -> str:
    """The batch table (Markdown; file names and errors escaped)."""
    rows = batch.table_rows(results)
    head = ("| file | structure | K 1/s | T1 s | T2 s | T3 s | T s | fit % | warnings | runtime s |\n"
            "|---|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for r in rows:
        name = escape_markdown(r["file"], 80)
        if r["error"] is not None:
            message = r["error"].removeprefix(f"{r['file']}: ")
            lines.append(f"| {name} | **error:** {escape_markdown(message)} | | | | | | | | |")
            continue
        params = " | ".join(_cell(r[p], r[f"{p}_lo"], r[f"{p}_hi"]) for p in batch.ROW_PARAMETERS)
        lines.append(f"| {name} | {r['structure']} | {params} | {_cell(r['fit_percent'])} | {r['warnings']} | "
                     f"{_cell(r['runtime_s'])} |")
    failed = sum(r["error"] is not None for r in rows)
    lines += ["", f"{len(rows) - failed} of {len(rows)} logs identified" + (f", {failed} failed." if failed else ".")]
    return "\n".join(lines)


def table_csv(results) -> bytes:
    """The table as the command line's ``--out table.csv`` writes it."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "batch.csv"
        batch.write_csv(results, path)
        return path.read_bytes()
