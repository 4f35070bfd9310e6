"""The lecturer in a real Chromium tab: types the token, unlocks the panel, pushes a lesson to a student.

Truths: the student session's own preset and settings after the push must
equal the lecturer session's, and the lecturer's page must show the roster
(the student's name, as the student's tab sent it).
"""

from __future__ import annotations

import pytest

from workbench.app.state.classroom import LESSON_FIELDS
from workbench.bench.browser import open_workbench, uuid_of, wait_for
from workbench.bench.classroom import open_classroom

pytestmark = pytest.mark.browser


def text_box(page, handle):
    """A text handle's input: in the innermost block holding its label and an input."""
    label = page.locator(f"label[for='{uuid_of(handle)}']")
    return page.locator("div", has=label).filter(has=page.locator("input")).last.locator("input").first


@pytest.fixture(scope="module")
def classroom_server():
    from workbench.app import serve
    from workbench.app.server import shutdown

    server = serve(host="127.0.0.1", port=0, vessel="patrol", block=False, recordings=None, classroom=True)
    yield server
    shutdown(server)


def test_the_lecturer_unlocks_in_the_page_and_pushes_to_a_student(chromium_context, classroom_server):
    hub = classroom_server.workbench_classroom
    page, lecturer = open_workbench(chromium_context, classroom_server, timeout_s=60)
    (student, spanel), = open_classroom(classroom_server, 1)
    try:
        wait_for(lambda: lecturer.client_id in hub.panels, 20)
        lpanel = hub.panels[lecturer.client_id]
        student.set_value(spanel.name_box, "Ada")
        box = text_box(page, lpanel.token_box)
        box.click()
        box.type("a-wrong-token")
        wait_for(lambda: lpanel.token_box.value == "a-wrong-token", 20)
        page.get_by_role("button", name="Unlock lecturer panel").click()
        page.get_by_text("Wrong token").wait_for(timeout=20_000)
        assert page.get_by_role("button", name="Push my lesson to every student").count() == 0

        box = text_box(page, lpanel.token_box)
        box.click()
        box.type(hub.state.token)
        wait_for(lambda: lpanel.token_box.value == hub.state.token, 20)
        page.get_by_role("button", name="Unlock lecturer panel").click()
        push = page.get_by_role("button", name="Push my lesson to every student")
        push.wait_for(timeout=20_000)
        page.get_by_text("Ada").first.wait_for(timeout=20_000)  # the roster, refreshed by the server

        lecturer.apply_scenario("10/10 zigzag")
        lecturer.configure(heading_noise_deg=0.25, warp=60)
        push.click()
        wait_for(lambda: spanel.lesson_number == 1, 30)
        page.get_by_text("Lesson 1 pushed to 1 of 1 student").wait_for(timeout=20_000)
        got, expected = spanel.session, lecturer
        assert got.vessel.key == expected.vessel.key == "cargo"
        assert {f: getattr(got.settings, f) for f in LESSON_FIELDS} == \
               {f: getattr(expected.settings, f) for f in LESSON_FIELDS}
    finally:
        student.close()
        page.close()
