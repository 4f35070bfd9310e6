"""How far a tab's simulation moves each tick, and how often a loaded server ticks.

Two rules, both headless (plain clocks in, numbers out):

* **Simulated time follows wall time × warp.** :class:`Pacer` owes
  ``warp × elapsed / Δt`` steps for every interval of wall time that
  passed while the loop ran, however late the tick that pays them is, and
  keeps the fraction for the next tick; so a tick that comes late catches
  up whole instead of losing the lateness. Only an interval longer than
  :data:`MAX_CATCH_UP_S` (a process stopped in a debugger, a suspended
  laptop) is cut to it, and the wall time cut is counted (:attr:`Pacer.lost_s`)
  instead of silently slowing the tab.
* **A loaded server ticks less often.** A tick's cost is mostly per call
  (a chunk of 20 steps costs about what one of 300 does, and every push
  of charts and scene is a fixed cost), so ticking less often is what
  frees the processor; the steps recorded stay the same.
  :class:`LoadGovernor` measures the process's CPU time over wall time
  (one Python process: the GIL caps it near one core) and how late the
  tabs' ticks come (a machine busy with other work starves the process
  without its CPU time showing it), and stretches every tab's tick period
  until the load is back within :data:`CPU_BUDGET` and ticks come on
  time; when the load falls the period shrinks back to its nominal value.
  A control change still wakes a tab's loop at once, whatever the period.
"""

from __future__ import annotations

import threading
import time

#: Longest wall interval one tick catches up, s; the rest of a longer gap is counted as lost.
MAX_CATCH_UP_S = 2.0
#: Fraction of one core the server aims to stay under by ticking less often.
CPU_BUDGET = 0.75
#: Mean ratio of a tick's actual interval to the period it asked for that still counts as on time.
LATE_OK = 1.25
#: Longest tick period over the nominal one (15 Hz stretched at most to 1 Hz).
MAX_STRETCH = 15.0
#: Wall time over which the load is measured before the stretch changes, s.
LOAD_WINDOW_S = 1.0
#: Exponent of each correction (< 1: part of the way each window, so the stretch settles
#: instead of swinging between two values).
GAIN = 0.6


class LoadGovernor:
    """One stretch factor of the tick period for every tab of a process, from its measured load.

    The cost of the tabs' ticks falls about as 1 / stretch, so each window the
    stretch is multiplied by ``ratio ** GAIN``, within [1, ``max_stretch``], where
    ``ratio`` is the larger of CPU load over budget and the ticks' mean lateness
    (actual interval over the period asked for, :meth:`report`) over :data:`LATE_OK`.

    Parameters
    ----------
    budget : fraction of one core to stay under
    clock, cpu_clock : wall and process CPU clocks, s (``time.monotonic``, ``time.process_time``)
    """

    def __init__(self, budget: float = CPU_BUDGET, max_stretch: float = MAX_STRETCH, window_s: float = LOAD_WINDOW_S,
                 clock=time.monotonic, cpu_clock=time.process_time):
        self.budget = float(budget)
        self.max_stretch = float(max_stretch)
        self.window_s = float(window_s)
        self.clock = clock
        self._cpu = cpu_clock
        self._lock = threading.Lock()
        self.stretch = 1.0
        self.load = 0.0  # CPU fraction of one core in the last full window
        self.lateness = 1.0  # mean actual tick interval over the period asked for, last full window
        self._t0 = clock()
        self._cpu0 = cpu_clock()
        self._late_sum = 0.0
        self._late_count = 0

    def report(self, lateness: float) -> None:
        """One tick came ``lateness`` times the period it asked for after the previous one."""
        with self._lock:
            self._late_sum += lateness
            self._late_count += 1

    def current(self) -> float:
        """The stretch now (measured again when a window has passed since the last measurement)."""
        with self._lock:
            now = self.clock()
            if now - self._t0 >= self.window_s:
                cpu = self._cpu()
                self.load = (cpu - self._cpu0) / (now - self._t0)
                self.lateness = self._late_sum / self._late_count if self._late_count else 1.0
                self._t0, self._cpu0, self._late_sum, self._late_count = now, cpu, 0.0, 0
                ratio = max(self.load / self.budget, self.lateness / LATE_OK, 1e-3)
                self.stretch = min(max(self.stretch * ratio ** GAIN, 1.0), self.max_stretch)
            return self.stretch


#: The governor of this process's tabs (all tabs share one processor budget).
PROCESS_LOAD = LoadGovernor()


class Pacer:
    """Steps owed to one tab's simulation, and its tick period.

    Parameters
    ----------
    dt : simulation step, s
    tick_s : nominal tick period, s (1 / push rate)
    governor : the load governor whose stretch lengthens the period (None: always nominal)
    max_catch_up_s : longest wall interval one tick catches up, s
    """

    def __init__(self, dt: float, tick_s: float, governor: LoadGovernor | None = PROCESS_LOAD,
                 max_catch_up_s: float = MAX_CATCH_UP_S):
        self.dt = float(dt)
        self.tick_s = float(tick_s)
        self.governor = governor
        self.max_catch_up_s = float(max_catch_up_s)
        self.owed = 0.0  # steps due but not yet taken (a fraction, or one step below the minimum chunk)
        self.lost_s = 0.0  # wall time not simulated: the part of intervals over max_catch_up_s
        self.steps_taken = 0
        self._clock = governor.clock if governor is not None else time.monotonic
        self._asked: tuple[float, float] | None = None  # (when, period) of the last period() answer

    def steps(self, elapsed_s: float, warp: float) -> int:
        """Steps to take now for ``elapsed_s`` of wall time at ``warp`` (0 until at least two are due:
        the sensor model reads Δt from a chunk's first two samples)."""
        elapsed_s = max(float(elapsed_s), 0.0)
        if elapsed_s > self.max_catch_up_s:
            self.lost_s += elapsed_s - self.max_catch_up_s
            elapsed_s = self.max_catch_up_s
        self.owed += warp * elapsed_s / self.dt
        n = int(self.owed)
        if n < 2:
            return 0
        self.owed -= n
        self.steps_taken += n
        return n

    def period(self) -> float:
        """Wall time until the next tick, s: the nominal period stretched by the server's load."""
        if self.governor is None:
            return self.tick_s
        now = self._clock()
        if self._asked is not None:
            when, asked = self._asked
            self.governor.report((now - when) / asked)
        period = self.tick_s * self.governor.current()
        self._asked = (now, period)
        return period
