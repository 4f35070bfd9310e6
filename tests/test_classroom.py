"""A classroom on one real viser server: the token, the push, the roster.

Raw WebSocket clients (:class:`workbench.bench.classroom.ListeningClient`,
each a full session, as a page would have) against ``serve(classroom=True)``.
Truths: the lecturer's own session (a push must leave every student's
settings, preset and vessel sliders equal to it), each student session's own
identification result (the roster must carry exactly it), and the standard
library's CSV reader.
"""

from __future__ import annotations

import csv
import io
import math

import pytest

from workbench.app.server import serve, shutdown
from workbench.app.state import classroom as state
from workbench.bench.browser import wait_for
from workbench.bench.classroom import lesson_marker, open_classroom, unlock
from workbench.identification import DEFAULT_METHOD
from workbench.ship.vessels import PATROL


@pytest.fixture
def room():
    srv = serve(host="127.0.0.1", port=0, vessel="patrol", block=False, recordings=None, classroom=True)
    clients = []
    srv.test_clients = clients
    yield srv
    for c in clients:
        c.close()
    shutdown(srv)


def tabs(srv, n):
    pairs = open_classroom(srv, n)
    srv.test_clients.extend(c for c, _ in pairs)
    return pairs


class Downloads:
    def __init__(self):
        self.files = []

    def send_file_download(self, name, content, save_immediately=False):
        self.files.append((name, content))


def handle_labels(gui) -> set:
    return {getattr(h._impl.props, "label", None) for h in gui._gui_input_handle_from_uuid.values()}


def test_the_token_is_checked_in_constant_time_and_tries_are_bounded():
    room = state.Classroom()
    assert not room.unlock(1, room.token[:-1] + ("A" if room.token[-1] != "A" else "B"))
    assert not room.unlock(1, None) and not room.unlock(1, {"token": room.token})
    assert room.unlock(2, " " + room.token + "\n")  # pasted with white space around it
    for _ in range(state.MAX_ATTEMPTS):
        room.unlock(3, "guess")
    assert not room.unlock(3, room.token) and not room.is_lecturer(3)
    assert room.new_lesson(1, "turning circle", "cargo", PATROL, None) is None  # a student records nothing


def test_without_the_token_nothing_unlocks_and_nothing_pushes(room):
    hub = room.workbench_classroom
    (lecturer, lpanel), (student, spanel) = tabs(room, 2)
    student.set_value(spanel.token_box, "not-the-token")
    wait_for(lambda: spanel.token_box.value == "not-the-token")
    student.click(spanel.unlock_button)
    wait_for(lambda: "Wrong token" in spanel.status.content)
    assert not hub.state.is_lecturer(spanel.tab)
    assert spanel.token_box.value == ""  # not left in the page
    assert spanel.push_button is None and spanel.roster is None and spanel.download is None
    assert not any("Push" in str(label) or "roster" in str(label) for label in handle_labels(spanel.gui))

    unlock(lecturer, lpanel, hub.state.token)
    assert hub.state.is_lecturer(lpanel.tab) and lpanel.token_box.value == ""
    # The student sends the lecturer's own push and download controls: not controls of its tab.
    student.click(lpanel.push_button)
    student.click(lpanel.download)
    student.set_value(spanel.name_box, "Ada")  # processed after the two clicks
    wait_for(lambda: spanel.name == "Ada")
    assert hub.state.lesson is None and spanel.lesson_number is None
    assert hub.push(spanel.tab) is None and hub.state.lesson is None
    sent = Downloads()
    spanel._send_roster(sent)
    assert sent.files == []


def lesson_view(session) -> dict:
    return {"vessel": session.vessel.key,
            "settings": {f: getattr(session.settings, f) for f in state.LESSON_FIELDS},
            "params": {f: getattr(session.params, f) for f in state.PARAM_FIELDS}}


def test_a_push_sets_every_student_up_as_the_lecturer_and_a_late_tab_too(room):
    hub = room.workbench_classroom
    (lecturer, lpanel), *students = tabs(room, 4)
    unlock(lecturer, lpanel, hub.state.token)
    lesson_tab = lpanel.session
    lesson_tab.apply_scenario("turning circle")  # the cargo ship: every student changes preset
    lesson_tab.controls.vessel["k_p"].value = 1.7
    lesson_tab.configure(heading_noise_deg=0.37, warp=77, controller="pd", k_d=30.0, omega0=3.5)
    assert lesson_tab.vessel.key == "cargo" and lesson_tab.params.k_p == 1.7
    students[0][1].session.configure(source="whole recording")  # a student's own choice
    marker = lesson_marker(1)
    for client, _ in students:
        client.watch(marker)
    lecturer.click(lpanel.push_button)
    wait_for(lambda: all(c.seen(marker) for c, _ in students), 60)
    expected = lesson_view(lesson_tab)
    for _, panel in students:
        assert panel.lesson_number == 1
        got = lesson_view(panel.session)
        assert got["vessel"] == expected["vessel"] and got["settings"] == expected["settings"]
        assert got["params"] == pytest.approx(expected["params"], rel=1e-12)
        assert panel.session.controls.warp.value == 77
        assert panel.session.controls.omega0.value == pytest.approx(math.log10(3.5), abs=1e-12)
    assert students[0][1].session.settings.source == "whole recording"
    records = {id(p.session.live.record) for _, p in students}
    assert len(records) == len(students)  # each keeps its own recording

    (late, late_panel), = tabs(room, 1)
    wait_for(lambda: late_panel.lesson_number == 1)  # set up as it joins
    assert lesson_view(late_panel.session)["settings"] == expected["settings"]


def test_the_roster_carries_a_students_identification_and_its_csv_parses(room):
    hub = room.workbench_classroom
    (lecturer, lpanel), (student, spanel) = tabs(room, 2)
    unlock(lecturer, lpanel, hub.state.token)
    student.set_value(spanel.name_box, "Grace")
    s = spanel.session
    s.configure(heading_noise_deg=0.0, rudder_noise_deg=0.0, outliers_percent=0.0, warp=200, excitation="multisine",
                method=DEFAULT_METHOD)
    # a minute of noise-free patrol data since that change
    wait_for(lambda: len(s.live.record) - s.live.record.segment_start() > 3000, 120)
    s.pause()
    assert s.start_identification(), s.controls.identify_status.content
    wait_for(lambda: s.result_payload is not None, 120)
    result = s.result

    row = next(r for r in hub.roster() if r.tab == spanel.tab)
    assert (row.name, row.role, row.vessel) == ("Grace", "student", "patrol")
    assert row.k_p == s.params.k_p and row.omega0 == s.settings.omega0
    assert (row.K, row.T1, row.T2, row.T3) == (result.K, result.T1, result.T2, result.T3)
    assert row.fit_percent == s.result_payload["metrics"]["heading_fit_percent"] and row.fit_percent > 90
    wait_for(lambda: f"{result.K:.4g}" in lpanel.roster.content and "Grace" in lpanel.roster.content, 10)

    sent = Downloads()
    lpanel._send_roster(sent)
    (name, content), = sent.files
    rows = list(csv.DictReader(io.StringIO(content.decode())))
    assert name.endswith(".csv") and len(rows) == 2
    mine = next(r for r in rows if int(r["tab"]) == spanel.tab)
    assert [float(mine[k]) for k in ("K", "T1", "T2", "T3")] == [result.K, result.T1, result.T2, result.T3]
    theirs = next(r for r in rows if int(r["tab"]) == lpanel.tab)
    assert theirs["role"] == "lecturer" and theirs["K"] == ""


def test_serve_prints_the_token_once_and_the_cli_takes_the_flag():
    from workbench.cli.commands import build_parser

    args = build_parser().parse_args(["serve", "--classroom", "--port", "0"])
    assert args.classroom is True
    text = state.start_lines("http://localhost:8080", "TOKEN123")
    assert text.count("TOKEN123") == 1 and "http://localhost:8080" in text
