"""Where the ship of one tab has been: its position and a decimated trail, as plain arrays (no GUI)."""

from __future__ import annotations

import itertools

import numpy as np

#: Every trail change takes the next number, so a view can tell whether it has drawn the latest.
_REVISIONS = itertools.count()


class Track:
    """The ship's simulated position (east, north), m, and a decimated trail of where it has been."""

    def __init__(self, trail_points: int = 900, trail_spacing_s: float = 2.0):
        self.position = np.zeros(2)
        self._trail = np.zeros((1, 2))  # (n, 2) array: copying it for a frame is one memcpy
        self._trail_points = trail_points
        self._spacing = trail_spacing_s
        self._samples = 0
        self.revision = next(_REVISIONS)  # changes whenever a trail point is added: the scene resends only then
        self.serial = self.revision  # which track this is (a reset starts a new one)

    def follow(self, north: np.ndarray, east: np.ndarray, dt: float) -> None:
        """Take the positions of the next samples (from the history), one every ``dt`` seconds."""
        if len(north) == 0:
            return
        path = np.column_stack([east, north]).astype(float)
        every = max(1, int(round(self._spacing / dt)))
        index = np.arange(self._samples + 1, self._samples + len(path) + 1)
        kept = path[index % every == 0]
        if len(kept):
            self._trail = np.concatenate([self._trail, kept])[-self._trail_points:]
            self.revision = next(_REVISIONS)
        self._samples += len(path)
        self.position = path[-1]

    def trail(self) -> np.ndarray:
        """Trail points (east, north) from the oldest kept to the current position, shape (n, 2)."""
        return np.concatenate([self._trail, self.position[None, :]])
