"""The Identify tab's batch: uploaded logs give the table ``identify LOG [LOG ...]`` gives.

A session on a real viser server (the ``session`` fixture) receives the
logs through its batch upload button's handler, one at a time and as a
zip. Truth: :func:`workbench.studies.batch.identify_logs` run in this
process on the same files from disk (the command line's batch), row for
row; the standard library's CSV reader for the download.
"""

from __future__ import annotations

import csv
import io
import zipfile

import viser

from fleet_logs import write_fleet
from support import FakeClient
from workbench.app.state import batch_uploads
from workbench.app.state.text import plain_text
from workbench.identification import IdentifyOptions
from workbench.studies import batch

#: Columns that are measured, not computed (the time each fit took).
TIMED = ("runtime_s",)


def upload(session, name, content):
    session.controls.batch.upload._impl.value = viser.UploadedFile(name, content)
    session.batch._on_upload()


def run_batch(session):
    assert session.batch.start()
    session.batch.join(300)
    assert not session.batch.running
    return session.batch.rows


def untimed(rows):
    return [{k: v for k, v in r.items() if k not in TIMED} for r in rows]


def test_uploaded_logs_give_the_command_lines_table_and_a_bad_one_its_error(session, tmp_path, monkeypatch):
    paths = write_fleet(tmp_path, 2, minutes=2.0)
    bad = tmp_path / "broken.csv"
    bad.write_bytes(b"time_s,heading_deg\n0,1\n0.1,2\n")
    for path in paths + [bad]:
        upload(session, path.name, path.read_bytes())
    assert "holds **3** log(s)" in session.controls.batch.status.content
    rows = run_batch(session)

    monkeypatch.chdir(tmp_path)  # the command line's files, by the names the page was given
    s = session.settings
    truth = batch.table_rows(batch.identify_logs([p.name for p in paths + [bad]], s.method,
                                                 IdentifyOptions(eso_discretisation=s.discretisation)))
    assert untimed(rows) == untimed(truth)
    assert [r["file"] for r in rows] == ["fleet-000.csv", "fleet-001.csv", "broken.csv"]
    assert rows[0]["error"] is None and rows[0]["K"] is not None and rows[0]["K_lo"] < rows[0]["K"] < rows[0]["K_hi"]
    error = rows[2]["error"]
    assert error and "\n" not in error and "rudder" in error
    table = plain_text(session.controls.batch.table.content)
    assert sum(line.startswith("| ") for line in table.splitlines()) == 4  # a header and one row per log
    assert "broken.csv | error: " in table.replace("**", "") and "2 of 3 logs identified, 1 failed" in table

    session.batch._send(session.client)
    name, content = session.client.downloads[-1]
    parsed = list(csv.DictReader(io.StringIO(content.decode())))
    assert name.endswith(".csv") and [r["file"] for r in parsed] == [r["file"] for r in rows]
    assert float(parsed[1]["T1"]) == rows[1]["T1"] and parsed[2]["error"] == error


def test_a_zip_adds_its_csv_members_and_a_bad_zip_is_one_line(session, tmp_path):
    paths = write_fleet(tmp_path, 2, minutes=1.0)
    packed = io.BytesIO()
    with zipfile.ZipFile(packed, "w") as archive:
        for p in paths:
            archive.write(p, f"logs/{p.name}")
        archive.writestr("logs/readme.txt", "not a log")
    upload(session, "fleet.zip", packed.getvalue())
    assert [name for name, _ in session.batch.files.items()] == [f"logs/{p.name}" for p in paths]
    assert [c for _, c in session.batch.files.items()] == [p.read_bytes() for p in paths]
    upload(session, "fleet.zip", b"PK\x03\x04 not really")
    assert "fleet.zip not added:" in plain_text(session.controls.batch.status.content)
    assert len(session.batch.files) == 2  # the good batch stays
    session.batch.clear()
    assert len(session.batch.files) == 0 and session.controls.batch.run.disabled


def test_a_zip_bomb_is_refused_before_it_is_inflated():
    packed = io.BytesIO()
    with zipfile.ZipFile(packed, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("huge.csv", b"0" * (batch_uploads.UPLOAD_LIMIT_BYTES + 1))
    files = batch_uploads.BatchFiles()
    message = files.add("bomb.zip", packed.getvalue())
    assert len(packed.getvalue()) < 2**20 and "over the" in message and len(files) == 0


def test_a_closed_tab_drops_its_batch(server):
    from workbench.app.session import Session

    s = Session(FakeClient(server), "patrol", scenario=None)
    try:
        s.batch.add("a.csv", b"time_s,heading_deg,rudder_deg\n")
        s.release()
        assert len(s.batch.files) == 0
    finally:
        server.gui.reset()
        server.scene.reset()
