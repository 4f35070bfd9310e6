"""A classroom on one server, headless: the lecturer's token, the lesson pushed, the roster.

``serve --classroom`` makes one secret token (:func:`new_token`). Whoever
types it into a tab's Classroom box becomes a lecturer for that tab
(:meth:`Classroom.unlock`, compared in constant time with
``hmac.compare_digest``); a lecturer pushes a :class:`Lesson` — vessel preset
and its slider values, scenario, settings — to every student tab, and reads
the roster (:func:`roster_row`, one row per open tab: role, name, vessel,
k_p, ω0, the lesson it runs, and its last identification K, T1, T2, T3, fit
%), as Markdown (:func:`roster_markdown`) or CSV (:func:`roster_csv`).

The token is typed into the page, not carried in the link: viser's page
opens its WebSocket without the page's query string, so the server never
sees one. Nothing here imports viser; the page side is
:mod:`workbench.app.controls.classroom`.
"""

from __future__ import annotations

import csv
import hmac
import io
import math
import secrets
import threading
from dataclasses import asdict, dataclass, field, fields

from workbench.app.state.settings import FIELD_NAMES
from workbench.app.state.text import escape_markdown

#: Bytes of randomness in the token (192 bits: guessing is hopeless, so no lock-out is needed
#: for safety; :data:`MAX_ATTEMPTS` only stops a tab from hammering the check).
TOKEN_BYTES = 24
#: Wrong tokens a tab may try before its box is refused for good.
MAX_ATTEMPTS = 10
#: The vessel sliders a lesson carries (the preset's K … n3 and the autopilot gain).
PARAM_FIELDS = ("K", "T1", "T2", "T3", "T_m", "k_p", "n1", "n3")
#: Settings that stay each student's own: which data they identify, how fast their 3D view
#: redraws (their machine), and the gear lag no control sets.
PERSONAL_FIELDS = ("source", "scene_hz", "servo_lag_s")
LESSON_FIELDS = tuple(f for f in FIELD_NAMES if f not in PERSONAL_FIELDS)
#: Longest student name kept.
MAX_NAME_CHARS = 40


def new_token() -> str:
    return secrets.token_urlsafe(TOKEN_BYTES)


def token_matches(expected: str, given) -> bool:
    """Whether ``given`` (anything a client sent) is the token; constant time in its content."""
    if not isinstance(given, str) or not given.strip():
        return False
    return hmac.compare_digest(expected.encode(), given.strip().encode("utf-8", "replace"))


def start_lines(address: str, token: str) -> str:
    """What ``serve --classroom`` prints once (the only place the token is ever written)."""
    return (f"Nomoto Workbench classroom\n"
            f"  students open:  {address}\n"
            f"  lecturer opens: {address}  and types this token into Classroom → Lecturer token:\n"
            f"                  {token}\n"
            f"  (Ctrl-C to stop)")


@dataclass(frozen=True)
class Lesson:
    """What a push sets in every student tab."""

    number: int
    scenario: str
    vessel: str  # preset name
    params: dict  # PARAM_FIELDS → value
    settings: dict  # LESSON_FIELDS → value

    def describe(self) -> str:
        """One line for the student's Classroom folder (numbered, so a student sees a new push)."""
        return (f"**Lesson {self.number}** from the lecturer: scenario *{escape_markdown(self.scenario)}*, "
                f"{escape_markdown(self.vessel)}, k_p = {self.params['k_p']:.4g}, "
                f"ω0 = {self.settings['omega0']:.3g} rad/s. Your own simulation, controls and recording go on.")


def lesson_of(number: int, scenario: str, vessel: str, params, settings) -> Lesson:
    """The lesson a lecturer's tab shows now (``params``: NomotoParams, ``settings``: Settings)."""
    return Lesson(int(number), str(scenario), str(vessel), {f: float(getattr(params, f)) for f in PARAM_FIELDS},
                  {f: getattr(settings, f) for f in LESSON_FIELDS})


@dataclass(frozen=True)
class RosterRow:
    tab: int
    role: str
    name: str
    vessel: str
    k_p: float
    omega0: float
    lesson: int | None
    method: str | None = None
    K: float | None = None
    T1: float | None = None
    T2: float | None = None
    T3: float | None = None
    fit_percent: float | None = None


ROSTER_COLUMNS = tuple(f.name for f in fields(RosterRow))


def roster_row(tab: int, lecturer: bool, name: str, vessel: str, params, settings, lesson: int | None,
               payload: dict | None) -> RosterRow:
    """One tab's row; ``payload`` is its last identification's results JSON (or None)."""
    found = {}
    if payload is not None:
        found = {"method": payload.get("method"), **{k: payload.get(k) for k in ("K", "T1", "T2", "T3")},
                 "fit_percent": (payload.get("metrics") or {}).get("heading_fit_percent")}
    return RosterRow(int(tab), "lecturer" if lecturer else "student", name, str(vessel), float(params.k_p),
                     float(settings.omega0), lesson, **found)


def _cell(value) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    return f"{value:.4g}" if isinstance(value, float) else escape_markdown(value, 60)


def roster_markdown(rows) -> str:
    if not rows:
        return "No tabs open."
    head = "| tab | role | name | vessel | k_p | ω0 | lesson | method | K | T1 | T2 | T3 | fit % |"
    lines = [head, "|" + "---|" * 13]
    for r in rows:
        lines.append("| " + " | ".join(_cell(getattr(r, c)) for c in ROSTER_COLUMNS) + " |")
    students = sum(r.role == "student" for r in rows)
    identified = sum(r.role == "student" and r.K is not None for r in rows)
    return "\n".join(lines + ["", f"{students} student(s) connected, {identified} with an identification."])


def roster_csv(rows) -> bytes:
    """The roster as CSV (full precision, empty cells for what a row lacks)."""
    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow(ROSTER_COLUMNS)
    for row in rows:
        values = asdict(row)
        writer.writerow(["" if values[c] is None else repr(values[c]) if isinstance(values[c], float)
                         else values[c] for c in ROSTER_COLUMNS])
    return out.getvalue().encode()


def clean_name(text) -> str:
    """A student's name as kept: one printable line, at most :data:`MAX_NAME_CHARS` characters."""
    if not isinstance(text, str):
        return ""
    text = "".join(c if c.isprintable() else " " for c in text).strip()
    return text[:MAX_NAME_CHARS]


@dataclass
class Classroom:
    """The classroom's state: its token, who unlocked it, the last lesson (thread-safe)."""

    token: str = field(default_factory=new_token, repr=False)
    lecturers: set = field(default_factory=set)
    attempts: dict = field(default_factory=dict)
    lesson: Lesson | None = None
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def unlock(self, tab: int, given) -> bool:
        """``given`` is the token: ``tab`` becomes a lecturer. Refused after :data:`MAX_ATTEMPTS` misses."""
        with self.lock:
            if self.attempts.get(tab, 0) >= MAX_ATTEMPTS:
                return False
            if token_matches(self.token, given):
                self.lecturers.add(tab)
                return True
            self.attempts[tab] = self.attempts.get(tab, 0) + 1
            return False

    def attempts_left(self, tab: int) -> int:
        with self.lock:
            return MAX_ATTEMPTS - self.attempts.get(tab, 0)

    def is_lecturer(self, tab: int) -> bool:
        with self.lock:
            return tab in self.lecturers

    def forget(self, tab: int) -> None:
        with self.lock:
            self.lecturers.discard(tab)
            self.attempts.pop(tab, None)

    def new_lesson(self, tab: int, scenario: str, vessel: str, params, settings) -> Lesson | None:
        """Record the lesson lecturer ``tab`` shows now; None (nothing recorded) for a student."""
        with self.lock:
            if tab not in self.lecturers:
                return None
            number = 1 if self.lesson is None else self.lesson.number + 1
            self.lesson = lesson_of(number, scenario, vessel, params, settings)
            return self.lesson
