"""The stakeholder's journey with their own data, in headless Chromium: upload → Identify → Validation.

Each of the four measured KVLCC2 zigzags (MARIN free-running model tests,
read from ``/work/shared/data/measured-zigzags/``, never copied into the
project) is uploaded through the page's upload button and identified with
the page's method. Truth: :func:`workbench.identification.identify` on the
same file read by the CLI's reader, with the options the page uses; the
page's K and T must equal it to the digits the page shows.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from workbench.bench.browser import open_tab, results_rows, upload_input, wait_for
from workbench.data.logio import read_log_csv
from workbench.identification import IdentifyOptions, identify

pytestmark = pytest.mark.browser

MEASURED = Path("/work/shared/data/measured-zigzags")
FILES = ("kvlcc2_marin_zz10.csv", "kvlcc2_marin_zz-10.csv", "kvlcc2_marin_zz20.csv", "kvlcc2_marin_zz-20.csv")


def _shown_rows(page) -> dict:
    return results_rows(page, 120.0)


def _same_to_shown_digits(shown: str, value: float) -> bool:
    """``value`` rounded to the decimals (fixed notation) or significant digits (e-notation) of ``shown``."""
    mantissa = shown.split("e")[0]
    if "e" in shown:
        digits = len(mantissa.replace("-", "").replace(".", "").lstrip("0"))
        return f"{value:.{max(digits - 1, 0)}e}" == f"{float(shown):.{max(digits - 1, 0)}e}"
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    return round(value, decimals) == pytest.approx(float(shown), abs=0.51 * 10.0 ** -decimals)


@pytest.mark.parametrize("name", FILES)
def test_a_measured_zigzag_uploaded_and_identified_as_the_cli_does(page_720, name):
    path = MEASURED / name
    if not path.exists():
        pytest.skip(f"{path} not found: the measured zigzags are third-party data kept outside the project")
    page, session = page_720
    open_tab(page, "Identify")
    upload_input(page, session.controls.upload).set_input_files(str(path))
    page.get_by_text(f"Loaded {name}").first.wait_for(timeout=30000)
    wait_for(lambda: session.uploaded is not None and session.settings.source == "uploaded file", 15)
    page.get_by_role("button", name="Identify", exact=True).click()
    open_tab(page, "Validation")
    rows = _shown_rows(page)
    wait_for(lambda: session.result is not None, 30)
    assert "Cannot identify" not in session.controls.identify_status.content
    assert "internal error" not in session.controls.identify_status.content

    method = session.settings.method
    truth = identify(read_log_csv(path), method, IdentifyOptions(eso_discretisation=session.settings.discretisation))
    for label, value in (("K (1/s)", truth.K), ("T (s)", truth.T1 + truth.T2 - truth.T3)):
        shown = rows[label][2]
        assert re.fullmatch(r"-?[\d.]+(e[-+]?\d+)?", shown), rows[label]
        assert _same_to_shown_digits(shown, value), (name, label, shown, value)
