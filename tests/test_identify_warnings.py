"""numpy's warnings on a successful ``identify`` go into the result's own warnings, not loose on stderr.

Hostile case 162 (:mod:`tests.hostile_logs`: an absurd heading in a patrol
log) is read and fitted, and numpy overflows along the way. Truth: the
process's stderr and its strict JSON.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from hostile_logs import case

ROOT = Path(__file__).resolve().parents[1]


def test_numpy_warnings_of_a_successful_fit_are_in_the_results_warnings(tmp_path):
    # A hostile log whose fit succeeds while numpy warns (a division by zero on the way); the
    # Norrbin loops run on Python floats, so their overflows no longer warn and case 162 is quiet.
    path = tmp_path / "case38-gentle.csv"
    path.write_bytes(case(38, gentle=True)[0])
    done = subprocess.run([sys.executable, "-m", "workbench", "identify", str(path), "--json"], cwd=ROOT,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stderr == ""
    warnings = json.loads(done.stdout)["warnings"]
    numerical = [w for w in warnings if w.startswith("numerical warning during the fit")]
    assert numerical and any("RuntimeWarning" in w for w in numerical), warnings
    assert len(numerical) <= 5 and all(len(w) <= 300 and "\n" not in w for w in numerical)
