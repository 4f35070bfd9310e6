"""What a session keeps: the recorded log and the recent history behind the plots.

:class:`Recorder` is a set of equally long float columns that grows by
chunks up to a capacity. When it is full it drops its oldest quarter (and
says so in :attr:`Recorder.dropped`), so the newest data are always there
and nothing is lost before the cap. Segments mark where the plant changed
(vessel, K, T1, T2, T3, T_m, k_p, or a reset): identification uses the data
since the last change by default, since one log with two plants in it fits
neither.

:class:`NoiseStream` hands out sensor errors chunk by chunk from blocks the
core's :class:`~workbench.simulation.SensorModel` draws, so a chunk of two
samples (time warp 1×) sees the same statistics, outliers included, as a
chunk of four hundred.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..records import Log

#: Columns of the recorded log (SI units; the CSV schema of ``identify``).
LOG_COLUMNS = ("t", "heading", "rudder", "rudder_cmd", "heading_set")


@dataclass
class Segment:
    """Samples from ``start`` on were made by one plant; ``label`` says which."""

    start: int
    label: str


class Recorder:
    """Columns of floats appended chunk by chunk, capped at ``capacity`` samples."""

    def __init__(self, columns, capacity: int):
        self.columns = tuple(columns)
        self.capacity = int(capacity)
        self._data = np.empty((len(self.columns), min(self.capacity, 4096)))
        self._index = {name: i for i, name in enumerate(self.columns)}
        self.size = 0
        self.dropped = 0
        self.segments: list[Segment] = []

    def __len__(self) -> int:
        return self.size

    def append(self, chunk: dict) -> None:
        """Append equally long arrays, one per column (missing columns are NaN)."""
        n = len(chunk[self.columns[0]])
        if n == 0:
            return
        if n > self.capacity:
            chunk = {k: v[-self.capacity:] for k, v in chunk.items()}
            n = self.capacity
        if self.size + n > self.capacity:
            self._drop(max(self.size + n - self.capacity, self.capacity // 4))
        if self.size + n > self._data.shape[1]:
            grown = np.empty((len(self.columns), min(self.capacity, max(2 * self._data.shape[1], self.size + n))))
            grown[:, :self.size] = self._data[:, :self.size]
            self._data = grown
        for name, i in self._index.items():
            value = chunk.get(name)
            self._data[i, self.size:self.size + n] = np.nan if value is None else value
        self.size += n

    def _drop(self, n: int) -> None:
        n = min(n, self.size)
        self._data[:, :self.size - n] = self._data[:, n:self.size]
        self.size -= n
        self.dropped += n
        kept = [Segment(max(s.start - n, 0), s.label) for s in self.segments]
        # Of segments pushed before the new start, only the last one still has data.
        self.segments = [s for i, s in enumerate(kept) if i + 1 == len(kept) or kept[i + 1].start > 0]

    def column(self, name: str, start: int = 0, stop: int | None = None) -> np.ndarray:
        """A view of one column, samples ``start:stop``."""
        stop = self.size if stop is None else min(stop, self.size)
        return self._data[self._index[name], start:stop]

    def tail(self, n: int) -> dict:
        """The last ``n`` samples of every column (views)."""
        start = max(self.size - int(n), 0)
        return {name: self._data[i, start:self.size] for name, i in self._index.items()}

    def last(self, name: str) -> float:
        return float(self._data[self._index[name], self.size - 1]) if self.size else float("nan")

    def mark(self, label: str) -> None:
        """Start a new segment at the next sample."""
        if self.segments and self.segments[-1].start == self.size:
            self.segments[-1] = Segment(self.size, label)
        else:
            self.segments.append(Segment(self.size, label))

    def segment_start(self) -> int:
        return self.segments[-1].start if self.segments else 0

    def clear(self) -> None:
        self.size = 0
        self.dropped = 0
        self.segments = []

    def to_log(self, start: int = 0, meta: dict | None = None) -> Log:
        """Samples ``start:`` of a recorder with :data:`LOG_COLUMNS` as a :class:`Log`."""
        col = lambda name: self.column(name, start).copy()  # noqa: E731
        heading_set = col("heading_set")
        rudder_cmd = col("rudder_cmd")
        return Log(t=col("t"), heading=col("heading"), rudder=col("rudder"),
                   rudder_cmd=None if np.all(np.isnan(rudder_cmd)) else rudder_cmd,
                   heading_set=None if np.any(np.isnan(heading_set)) else heading_set,
                   meta=dict(meta or {}))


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
