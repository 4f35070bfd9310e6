"""What a session keeps: the recorded log and the recent history behind the plots.

:class:`Recorder` is a set of equally long numpy columns (one array each,
with its own dtype) that grows by doubling up to a capacity in samples.
When it is full its oldest quarter leaves memory, and the counter
:attr:`Recorder.dropped` says how many samples did. What happens to them
depends on the recorder:

* the plot history (no spill) forgets them: the plots show a window far
  shorter than the capacity;
* the log (``spill=True``) has every chunk also written to a row file
  as it is recorded (:mod:`~workbench.app.state.unsaved`: named in the
  server's recordings folder, so a killed server's logs are recovered by
  the next one, :func:`recover_unsaved`), so nothing recorded is lost:
  :meth:`Recorder.to_log` with ``include_spilled=True`` gives the whole
  recording back (the CSV saved when a tab closes), while identification
  and the EKF read the part in memory.

The log's capacity is a memory budget, not a span of simulated time: the
time column and the heading are float64 (the heading is unwrapped and can
grow large), the rudder columns float32 (7 significant digits, far below
any rudder indicator's resolution), 28 bytes a sample; the default
450 000 samples (2.5 h at 50 Hz) is 12.6 MB per tab.

Segments mark where the plant changed (vessel, K, T1, T2, T3, T_m, k_p, the
rudder gear, speed, the true ship, or a reset): identification uses the data since the last change by default,
since one log with two plants in it fits neither.

:class:`NoiseStream` hands out sensor errors chunk by chunk from blocks the
core's :class:`~workbench.simulation.run.SensorModel` draws, so a chunk of two
samples (time warp 1×) sees the same statistics, outliers included, as a
chunk of four hundred.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.data.logio import write_log_csv
from workbench.errors import WorkbenchError
from workbench.data.records import Log
from workbench.app.state.recording_meta import RECOVERED_SOURCE
from workbench.app.state.unsaved import RowFile, metadata_path, orphans, read_metadata, read_rows

#: Columns of the recorded log (SI units; the CSV schema of ``identify``).
LOG_COLUMNS = ("t", "heading", "rudder", "rudder_cmd", "heading_set")
#: Storage type of each log column (see the module docstring).
LOG_DTYPES = {"t": np.float64, "heading": np.float64, "rudder": np.float32, "rudder_cmd": np.float32,
              "heading_set": np.float32}


@dataclass
class Segment:
    """Samples from ``start`` on were made by one plant; ``label`` says which, ``t_s`` the time of
    its first sample (kept when that sample has left memory; None until it is recorded)."""

    start: int
    label: str
    t_s: float | None = None


class Recorder:
    """Numpy columns appended chunk by chunk, at most ``capacity`` samples in memory.

    Parameters
    ----------
    columns : column names
    capacity : samples kept in memory
    dtypes : name → numpy dtype (default float64 for every column)
    spill : keep every sample in a row file too, so the oldest leave memory without being forgotten
    """

    def __init__(self, columns, capacity: int, dtypes: dict | None = None, spill: bool = False):
        self.columns = tuple(columns)
        self.capacity = int(capacity)
        self.dtypes = {name: np.dtype((dtypes or {}).get(name, np.float64)) for name in self.columns}
        start = min(self.capacity, 4096)
        self._data = {name: np.empty(start, dtype=self.dtypes[name]) for name in self.columns}
        self.size = 0
        self.dropped = 0
        self.segments: list[Segment] = []
        self._spill = RowFile(self.columns) if spill else None

    def __len__(self) -> int:
        return self.size

    @property
    def bytes_in_memory(self) -> int:
        return sum(a.nbytes for a in self._data.values())

    @property
    def spilled(self) -> int:
        """Samples no longer in memory, kept in the row file only (0 without spill)."""
        return self.dropped if self._spill is not None else 0

    def append(self, chunk: dict) -> None:
        """Append equally long arrays, one per column (missing columns are NaN)."""
        n = len(chunk[self.columns[0]])
        if n == 0:
            return
        if self._spill is not None:
            # rows as stored (each column through its storage type), written as float64
            rows = np.empty((n, len(self.columns)))
            for j, name in enumerate(self.columns):
                value = chunk.get(name)
                rows[:, j] = np.nan if value is None else np.asarray(value, self.dtypes[name])
            self._spill.append(rows)
        if n > self.capacity:
            self._drop(self.size)  # everything in memory is older than this chunk
            self.dropped += n - self.capacity
            chunk = {k: (None if v is None else v[-self.capacity:]) for k, v in chunk.items()}
            n = self.capacity
        if self.size + n > self.capacity:
            self._drop(max(self.size + n - self.capacity, self.capacity // 4))
        length = len(self._data[self.columns[0]])
        if self.size + n > length:
            grown = min(self.capacity, max(2 * length, self.size + n))
            for name, old in self._data.items():
                new = np.empty(grown, dtype=old.dtype)
                new[:self.size] = old[:self.size]
                self._data[name] = new
        for name, column in self._data.items():
            value = chunk.get(name)
            column[self.size:self.size + n] = np.nan if value is None else value
        self.size += n
        last = self.segments[-1] if self.segments else None
        if last is not None and last.t_s is None and "t" in self._data and last.start < self.size:
            last.t_s = float(self._data["t"][last.start])

    def _drop(self, n: int) -> None:
        n = min(n, self.size)
        self.dropped += n  # (already in the row file, if any)
        for column in self._data.values():
            column[:self.size - n] = column[n:self.size]
        self.size -= n
        kept = [Segment(max(s.start - n, 0), s.label, s.t_s) for s in self.segments]
        # Of segments pushed before the new start, only the last one still has data.
        self.segments = [s for i, s in enumerate(kept) if i + 1 == len(kept) or kept[i + 1].start > 0]

    def column(self, name: str, start: int = 0, stop: int | None = None) -> np.ndarray:
        """A view of one column, samples ``start:stop`` of those in memory."""
        stop = self.size if stop is None else min(stop, self.size)
        return self._data[name][start:stop]

    def tail(self, n: int) -> dict:
        """The last ``n`` samples of every column (views)."""
        start = max(self.size - int(n), 0)
        return {name: column[start:self.size] for name, column in self._data.items()}

    def last(self, name: str) -> float:
        return float(self._data[name][self.size - 1]) if self.size else float("nan")

    def mark(self, label: str) -> None:
        """Start a new segment at the next sample."""
        if self.segments and self.segments[-1].start == self.size:
            self.segments[-1] = Segment(self.size, label)
        else:
            self.segments.append(Segment(self.size, label))

    def describe(self, meta: dict) -> None:
        """State the recording's metadata beside its row file (spill only), for a later recovery."""
        if self._spill is not None:
            self._spill.describe(meta)

    def segment_start(self) -> int:
        return self.segments[-1].start if self.segments else 0

    def clear(self) -> None:
        self.size = 0
        self.dropped = 0
        self.segments = []
        if self._spill is not None:
            self._spill.clear()

    def spilled_columns(self) -> dict:
        """The samples no longer in memory, read back from the row file, column by column (float64)."""
        if not self.spilled:
            return {name: np.zeros(0) for name in self.columns}
        rows = self._spill.read(self.dropped)
        return {name: rows[:, i] for i, name in enumerate(self.columns)}

    def to_log(self, start: int = 0, meta: dict | None = None, include_spilled: bool = False) -> Log:
        """Samples ``start:`` in memory of a recorder with :data:`LOG_COLUMNS` as a float64 :class:`Log`;
        with ``include_spilled`` the spilled samples come first (the whole recording)."""
        old = self.spilled_columns() if include_spilled else None

        def col(name):
            recent = self.column(name, start).astype(np.float64)
            return recent if old is None else np.concatenate([old[name], recent])

        return log_from_columns({name: col(name) for name in LOG_COLUMNS}, meta)

    def close(self) -> None:
        """Release the memory, and close and remove the row file."""
        if self._spill is not None:
            self._spill.close()
            self._spill = None
        self._data = {name: np.empty(0, dtype=dt) for name, dt in self.dtypes.items()}
        self.size = 0


def log_from_columns(columns: dict, meta: dict | None = None) -> Log:
    """A :class:`Log` of float64 :data:`LOG_COLUMNS` (a command column all NaN, or a set-point
    with any NaN, was not recorded)."""
    heading_set, rudder_cmd = columns["heading_set"], columns["rudder_cmd"]
    return Log(t=columns["t"], heading=columns["heading"], rudder=columns["rudder"],
               rudder_cmd=None if np.all(np.isnan(rudder_cmd)) else rudder_cmd,
               heading_set=None if np.any(np.isnan(heading_set)) else heading_set,
               meta=dict(meta or {}))


def recover_unsaved(recordings: Path, folder: Path) -> list[tuple[Path, int]]:
    """Turn the row files in ``folder`` that no live process holds (a killed server's tabs) into
    saved recordings in ``recordings``, as a closed tab's CSV; ``(path, samples)`` of each.

    A file that is not a log's row file, or holds fewer than two samples, is removed with nothing
    saved; one whose CSV cannot be written is left for a later start.
    """
    recovered = []
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for k, (path, fh) in enumerate(orphans(folder)):
        try:
            try:
                columns, rows = read_rows(path)
            except ValueError:
                columns, rows = (), np.zeros((0, 0))
            if set(LOG_COLUMNS) <= set(columns) and len(rows) >= 2:
                log = log_from_columns({name: rows[:, columns.index(name)] for name in LOG_COLUMNS},
                                       {**read_metadata(path), "source": RECOVERED_SOURCE})
                target = recordings / f"nomoto_recovered_{stamp}_{k}.csv"
                try:
                    recordings.mkdir(parents=True, exist_ok=True)
                    write_log_csv(log, target)
                except (OSError, WorkbenchError):
                    continue  # kept for a later start that can write
                recovered.append((target, len(log)))
            path.unlink()
            metadata_path(path).unlink(missing_ok=True)
        finally:
            fh.close()
    return recovered


class NoiseStream:
    """Heading and rudder sensor errors (rad) for consecutive chunks of any length."""

    def __init__(self, sensor_factory, block: int = 5000):
        """``sensor_factory(seed)`` returns a SensorModel; each block uses the next seed."""
        self._factory = sensor_factory
        self._block = block
        self._seed = 0
        self._heading = np.zeros(0)
        self._rudder = np.zeros(0)

    def take(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        while self._heading.size < n:
            heading, rudder = self._factory(self._seed).draw(self._block)
            self._seed += 1
            self._heading = np.concatenate([self._heading, heading])
            self._rudder = np.concatenate([self._rudder, rudder])
        out = self._heading[:n], self._rudder[:n]
        self._heading, self._rudder = self._heading[n:], self._rudder[n:]
        return out
