"""The classroom in the page: every tab's Classroom folder, the lecturer's push and roster.

A :class:`ClassroomHub` serves one ``serve --classroom`` server. Each tab
gets a Classroom folder (:class:`TabPanel`): the lesson it runs, a name box,
and a token box with an Unlock button. The lecturer's controls (push, roster,
roster CSV) are *built* only in a tab that typed the token
(:meth:`~workbench.app.state.classroom.Classroom.unlock`), so a student's
page holds no handle that could push or read the roster; their callbacks
check the tab's role again anyway. The token box is emptied as soon as it
is read, and the token is never written anywhere.

A push records the lecturer's tab as a :class:`~workbench.app.state.classroom.Lesson`
and applies it to every student session through the session's own
``apply_scenario``, ``set_preset``, vessel sliders and ``configure``; a tab
that opens later gets the last lesson as it joins. The lecturers' rosters
are refreshed once a second by one thread.
"""

from __future__ import annotations

import math
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import viser

from workbench.app.controls.panel import omega0_text
from workbench.app.state import classroom as state
from workbench.app.state.scenarios import SCENARIOS

#: Roster refreshes per second.
ROSTER_HZ = 1.0
#: Student tabs a push sets up at once (their sessions have locks of their own; 4 and 32 measured
#: the same with 30 tabs: the interpreter, not the threads, is the limit).
PUSH_THREADS = 8


def apply_lesson(session, lesson: state.Lesson) -> None:
    """Set ``session`` up as ``lesson`` says: scenario, preset, vessel sliders, then every lesson setting.

    Its page's updates leave as one batch: one wake-up of viser's sender instead of a few hundred.
    """
    with session.client.atomic():
        _apply_lesson(session, lesson)


def _apply_lesson(session, lesson: state.Lesson) -> None:
    session.apply_scenario(lesson.scenario)
    if session.vessel.key != lesson.vessel:
        session.set_preset(lesson.vessel)
    c = session.controls
    omega0 = lesson.settings["omega0"]
    session._suspend = True
    try:
        for name, handle in c.vessel.items():
            handle.value = lesson.params[name]
        # The log-ω0 slider and the pole boxes are bound apart from the other settings.
        c.omega0.value = math.log10(omega0)
        c.omega0_value.content = omega0_text(c.omega0.value)
        for handle, pole in zip(c.eso_poles, lesson.settings["eso_poles"]):
            handle.value = pole
    finally:
        session._suspend = False
    session._apply_vessel_sliders()
    session.configure(**lesson.settings)


class TabPanel:
    """One tab's Classroom folder."""

    def __init__(self, hub: "ClassroomHub", session):
        self.hub = hub
        self.session = session
        self.tab = session.client_id
        self.name = ""
        self.lesson_number: int | None = None
        gui = self.gui = session.gui
        self.folder = gui.add_folder("Classroom", expand_by_default=True)
        with self.folder:
            self.lesson_text = gui.add_markdown("No lesson pushed yet: the lecturer's lesson will appear here.")
            self.name_box = gui.add_text("Your name (shown to the lecturer)", initial_value="")
            self.token_box = gui.add_text("Lecturer token", initial_value="",
                                          hint="Lecturers only: paste the token the server printed")
            self.unlock_button = gui.add_button("Unlock lecturer panel", icon=viser.Icon.LOCK_OPEN)
            self.status = gui.add_markdown("")
        self.push_button = self.roster = self.download = None
        self.name_box.on_update(lambda _: self._on_name())
        self.unlock_button.on_click(lambda _: self._on_unlock())

    @property
    def lecturer(self) -> bool:
        return self.hub.state.is_lecturer(self.tab)

    def _on_name(self) -> None:
        self.name = state.clean_name(self.name_box.value)

    def _on_unlock(self) -> None:
        given = self.token_box.value
        self.token_box.value = ""  # the token does not stay in the page
        if self.lecturer:
            return
        if not self.hub.state.unlock(self.tab, given):
            left = self.hub.state.attempts_left(self.tab)
            self.status.content = (f"**Wrong token.** {left} tries left." if left > 0 else
                                   "**Wrong token.** No tries left in this tab.")
            if left <= 0:
                self.unlock_button.disabled = self.token_box.disabled = True
            return
        self.token_box.visible = self.unlock_button.visible = False
        self.status.content = "**You are the lecturer.** Set up your lesson in this tab, then push it."
        gui = self.gui
        with self.folder:
            push = gui.add_button("Push my lesson to every student", icon=viser.Icon.SEND,
                                  hint="Vessel, scenario and settings of this tab, to every student tab")
            download = gui.add_button("Download roster CSV", icon=viser.Icon.DOWNLOAD)
            roster = gui.add_markdown(state.roster_markdown(self.hub.roster()))
        push.on_click(lambda _: self.hub.push(self.tab))
        download.on_click(lambda e: self._send_roster(e.client or self.session.client))
        self.roster, self.download = roster, download
        self.push_button = push  # last: the lecturer's panel is complete once this is set
        self.hub.start_refresh()

    def _send_roster(self, client) -> None:
        if self.lecturer:
            client.send_file_download("classroom_roster.csv", state.roster_csv(self.hub.roster()),
                                      save_immediately=True)

    def show_lesson(self, lesson: state.Lesson) -> None:
        self.lesson_number = lesson.number
        self.lesson_text.content = lesson.describe()


class ClassroomHub:
    """The classroom of one server: ``tabs`` is its :class:`~workbench.app.server.Tabs`."""

    def __init__(self, tabs, classroom: state.Classroom | None = None):
        self.tabs = tabs
        self.state = classroom or state.Classroom()
        self.panels: dict[int, TabPanel] = {}
        self.lock = threading.Lock()
        self.push_lock = threading.Lock()  # one push at a time, in order
        self._refresh: threading.Thread | None = None
        self.last_push: dict | None = None  # {"lesson": n, "students": k, "failed": [...]}

    def join(self, session) -> TabPanel:
        panel = TabPanel(self, session)
        with self.lock:
            self.panels[session.client_id] = panel
        if session.client_id not in self.tabs.sessions:  # the tab left while this was built
            self.leave(session.client_id)
            return panel
        lesson = self.state.lesson
        if lesson is not None:
            self._apply(panel, self._hold(session), lesson)
        return panel

    def leave(self, tab: int) -> None:
        with self.lock:
            self.panels.pop(tab, None)
        self.state.forget(tab)

    @staticmethod
    def _hold(session) -> bool:
        """Stop ``session`` stepping (its page still updates); whether it was running."""
        with session.lock:
            running, session.running = session.running, False
        return running

    def _apply(self, panel: TabPanel, running: bool, lesson: state.Lesson) -> bool:
        session = panel.session
        try:
            apply_lesson(session, lesson)
            panel.show_lesson(lesson)
            return True
        except Exception:  # noqa: BLE001 - a tab closing meanwhile: its session is gone, the others go on
            return False
        finally:
            with session.lock:
                session.running = running
            session.poke()

    def push(self, tab: int) -> state.Lesson | None:
        """Push lecturer ``tab``'s lesson to every student tab; None (nothing done) unless ``tab`` is one."""
        with self.lock:
            panel = self.panels.get(tab)
        if panel is None or not self.state.is_lecturer(tab):
            return None
        s = panel.session
        scenario = s.controls.scenario.value
        if scenario not in SCENARIOS:
            panel.status.content = "**Not pushed:** choose a scenario in the Run tab first."
            return None
        with self.push_lock:
            lesson = self.state.new_lesson(tab, scenario, s.vessel.key, s.params, s.settings)
            if lesson is None:
                return None
            panel.show_lesson(lesson)
            with self.lock:
                students = [p for t, p in self.panels.items() if not self.state.is_lecturer(t)]
            # Every student's ship restarts at rest with the lesson anyway: the loops stop stepping
            # until their tab is set up, so the push has the interpreter mostly to itself.
            started = time.monotonic()
            running = [self._hold(p.session) for p in students]
            with ThreadPoolExecutor(max(1, min(PUSH_THREADS, len(students))),
                                    thread_name_prefix="classroom-push") as pool:
                done = list(pool.map(lambda pr: self._apply(*pr, lesson), zip(students, running)))
        self.last_push = {"lesson": lesson.number, "students": len(students), "reached": sum(done),
                          "set_up_s": time.monotonic() - started}
        panel.status.content = (f"**Lesson {lesson.number} pushed** to {sum(done)} of {len(students)} "
                                f"student tab(s).")
        return lesson

    def roster(self) -> list[state.RosterRow]:
        with self.lock:
            panels = sorted(self.panels.items())
        rows = []
        for tab, p in panels:
            s = p.session
            if s.live is None:
                continue  # closed meanwhile
            rows.append(state.roster_row(tab, self.state.is_lecturer(tab), p.name, s.vessel.key, s.params, s.settings,
                                         p.lesson_number, s.result_payload))
        return rows

    def start_refresh(self) -> None:
        with self.lock:
            if self._refresh is not None:
                return
            self._refresh = threading.Thread(target=self._refresh_loop, daemon=True, name="classroom-roster")
        self._refresh.start()

    def _refresh_loop(self) -> None:
        stop = threading.Event()
        while not self.tabs.closing:
            with self.lock:
                lecturers = [p for t, p in self.panels.items() if self.state.is_lecturer(t) and p.roster]
            if lecturers:
                text = state.roster_markdown(self.roster())
                for p in lecturers:
                    if p.roster.content != text:
                        p.roster.content = text
            stop.wait(1.0 / ROSTER_HZ)
