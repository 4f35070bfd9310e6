"""A recording's rows on disk as they are recorded, so a server killed outright loses no tab's log.

:class:`RowFile` is where a :class:`~workbench.app.state.recording.Recorder`
with spill writes every chunk it records (float64 rows after a one-line
header naming the columns), not only the samples that leave memory. When
the process has a folder for it (:func:`use_folder`; the server gives
``<recordings>/unsaved``) the file is named and holds an exclusive
``flock`` for as long as its recorder is open; otherwise it is an
anonymous temporary file, as before.

A tab that closes normally (or a server stopped by a signal) saves its
recording as CSV and removes its row file. A server killed by SIGKILL, the
OOM killer or a power cut cannot; its row files stay, and since the
kernel drops a dead process's locks, :func:`orphans` finds them unlocked:
the next server on the same folder turns each into an ordinary saved
recording (:func:`~workbench.app.state.recording.recover_unsaved`). A file
still locked belongs to a live server sharing the folder and is left alone.
Rows a kill cut in half are dropped. Beside each named row file, a small JSON
file states what the recording ran (:meth:`RowFile.describe`), so the
recovered CSV names the vessel, sensor and gear as a closed tab's does.
"""

from __future__ import annotations

import itertools
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from workbench.data.jsonsafe import to_jsonable

try:
    import fcntl
except ImportError:  # not POSIX: row files stay anonymous
    fcntl = None

#: First bytes of a row file's header line.
MAGIC = b"nomoto-workbench rows float64 "
#: Ending of a row file's name.
SUFFIX = ".rows"
#: Sub-folder of the recordings folder the server keeps row files in.
FOLDER_NAME = "unsaved"

_folder: Path | None = None
_serial = itertools.count()


def use_folder(folder: Path | str | None) -> None:
    """Name new row files in ``folder`` from now on (None: anonymous temporary files).

    One setting per process: the server sets it when it starts.
    """
    global _folder
    _folder = None if folder is None or fcntl is None else Path(folder)


def _lock(fh) -> bool:
    """Take the file's exclusive lock without waiting; False if another open file holds it."""
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except BlockingIOError:
        return False


class RowFile:
    """Rows of ``len(columns)`` float64 values appended to one file.

    Named in the folder of :func:`use_folder` (if any) and locked while open;
    anonymous otherwise, or if that folder cannot be written.
    """

    def __init__(self, columns):
        self.columns = tuple(columns)
        self.header = MAGIC + ",".join(self.columns).encode() + b"\n"
        self.path: Path | None = None
        self._fh = None
        if _folder is not None:
            try:
                _folder.mkdir(parents=True, exist_ok=True)
                path = _folder / f"nomoto-{os.getpid()}-{next(_serial)}{SUFFIX}"
                self._fh = open(path, "w+b")
                _lock(self._fh)
                self.path = path
            except OSError:
                self._fh = None
        if self._fh is None:
            self._fh = tempfile.TemporaryFile(prefix="nomoto-recording-")
        self._fh.write(self.header)
        self._fh.flush()

    def append(self, rows: np.ndarray) -> None:
        """Write rows (n × columns); they reach the kernel at once (a kill of this process keeps them)."""
        self._fh.seek(0, 2)
        np.ascontiguousarray(rows, dtype=np.float64).tofile(self._fh)
        self._fh.flush()

    def describe(self, meta: dict) -> None:
        """State what the rows are (the recording's metadata) in a file beside them, for a recovery;
        replaced whole, so a kill mid-write leaves the previous statement."""
        if self.path is None:
            return
        target = metadata_path(self.path)
        try:
            scratch = target.with_name(target.name + ".new")
            scratch.write_text(json.dumps(to_jsonable(meta)[0]))
            os.replace(scratch, target)
        except OSError:
            pass  # the rows themselves are what must survive; a recovery without it names less

    def read(self, n_rows: int) -> np.ndarray:
        """The first ``n_rows`` rows (n × columns)."""
        self._fh.flush()
        self._fh.seek(len(self.header))
        return np.fromfile(self._fh, dtype=np.float64, count=n_rows * len(self.columns)).reshape(-1, len(self.columns))

    def clear(self) -> None:
        self._fh.truncate(len(self.header))

    def close(self) -> None:
        """Close and remove the file (the recording is saved, or given up)."""
        if self._fh is None:
            return
        self._fh.close()
        self._fh = None
        if self.path is not None:
            for path in (self.path, metadata_path(self.path)):
                try:
                    path.unlink()
                except FileNotFoundError:
                    pass


def metadata_path(path: Path) -> Path:
    """Where :meth:`RowFile.describe` states what the row file ``path`` holds."""
    return path.with_name(path.name + ".meta.json")


def read_metadata(path: Path) -> dict:
    """What :meth:`RowFile.describe` stated of the row file ``path``; {} when nothing readable was."""
    try:
        meta = json.loads(metadata_path(path).read_text())
    except (OSError, ValueError):
        return {}
    return meta if isinstance(meta, dict) else {}


def read_rows(path: Path) -> tuple[tuple[str, ...], np.ndarray]:
    """(columns, rows) of a row file; whole rows only. Raises ValueError for a file that is not one."""
    with open(path, "rb") as fh:
        header = fh.readline()
        if not header.startswith(MAGIC) or not header.endswith(b"\n"):
            raise ValueError(f"{path.name}: not a workbench row file")
        columns = tuple(header[len(MAGIC):-1].decode().split(","))
        values = np.fromfile(fh, dtype=np.float64)
    whole = values.size // len(columns) * len(columns)
    return columns, values[:whole].reshape(-1, len(columns))


def orphans(folder: Path):
    """Row files in ``folder`` no live process holds, oldest first; each yielded with its lock held
    (``(path, open file)``; the caller closes the file after removing it)."""
    if fcntl is None or not folder.is_dir():
        return
    for path in sorted(folder.glob(f"*{SUFFIX}"), key=lambda p: p.stat().st_mtime):
        try:
            fh = open(path, "r+b")
        except OSError:
            continue
        if not _lock(fh):
            fh.close()  # a live server writes it
            continue
        yield path, fh
