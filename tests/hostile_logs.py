"""Hostile CSV logs: a deterministic mutator of valid simulated logs, and the checks every outcome must pass.

Case ``k`` of seed ``s`` is always the same bytes (``np.random.default_rng([s, k])``),
so a failure found in a long run is replayed by its number. A case starts
from a valid log (patrol or cargo, simulated), then maybe distorts its
numbers (absurd headings, white-noise rudder, time steps of 1e-300 s, ...),
renders it with a random but legal dialect (column order, radians, quotes,
extra columns), then applies text mutations (hostile cells, lines dropped,
duplicated, stretched to thousands of cells, header damage) and byte
mutations (CR-only ends, UTF-16, NUL bytes, truncation).

Run ``python -m tests.hostile_logs 10000`` (from the checkout) for a long run outside the suite:
it reports tracebacks, over-long or multi-line errors, errors that name no
line or column, and the slowest cases.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
import sys
import time
from functools import lru_cache

import numpy as np

from workbench.errors import MAX_ERROR_LINE, LogFormatError
from workbench.data.logio import read_log_csv
from workbench.ship.fleet import vessel_named

HOSTILE_CELLS = [
    "", " ", "nan", "NaN", "inf", "-inf", "1e400", "1e19", "-1e19", "1e308", "1e-300", "5e-324", "abc",
    '"', '"unterminated', '""', '"1.5"', "x" * 200_000, "9" * 200_000, "\x1b[31mred\x1b[0m",
    "\x1b]0;title\x07", "\x00", "\u202e", "é", "١", "1_0", "0x10", "1;5", "--1", "+1", ".5", "1e", ".",
    '<iframe srcdoc="<script>alert(1)</script>">', "\t", "1 2", '"a\nb"', "\ufeff1", "1" * 5000, "True",
    "None", "-0", "1e-5", "360", "720", "-90.0001", "89.9", "'1'", "1,5", "\x0b", "\u2028", "12:00:01",
]
HEADER_NAMES = ["time_s", "heading_deg", "heading_rad", "rudder_deg", "rudder_rad", "rudder_cmd_deg",
                "heading_set_deg", "Time_S", " heading_deg ", "HEADING_DEG", "rudder", "x" * 300_000,
                "\x1b[2J", '"time_s', "<b>bold</b>", "time_s\x00", "héading_deg", ""]


@lru_cache(maxsize=None)
def base_logs():
    """Two valid logs (patrol 60 s at 20 Hz, cargo 600 s at 2 Hz), lightly noisy, as degree arrays."""
    from workbench.experiments import excitation
    from workbench.simulation import run as simulation


    logs = []
    for vessel, duration, dt in (("patrol", 60.0, 0.05), ("cargo", 600.0, 0.5)):
        params = vessel_named(vessel).params
        exc = excitation.from_name("multisine", params, seed=1)
        sensor = simulation.SensorModel(heading_sigma_deg=0.02, rudder_sigma_deg=0.02, seed=1)
        _, log = simulation.run(params, exc, duration, dt=dt, sensor=sensor)
        logs.append({"time_s": log.t, "heading_deg": np.rad2deg(log.heading),
                     "rudder_deg": np.rad2deg(log.rudder), "rudder_cmd_deg": np.rad2deg(log.rudder_cmd)})
    return logs


def _pick(options: list[str], rng) -> str:
    return options[int(rng.integers(len(options)))]  # (rng.choice would copy the list into an array)


def _numeric(cols: dict, rng) -> str:
    """Distort the numbers (still a well-formed file); returns what was done."""
    n = len(cols["time_s"])
    k = int(rng.integers(n))
    choice = int(rng.integers(16))
    t, h, r = cols["time_s"], cols["heading_deg"], cols["rudder_deg"]
    if choice == 0:
        h[k] = 1e19
    elif choice == 1:
        cols["rudder_deg"] = rng.normal(0, 10, n).clip(-35, 35)
    elif choice == 2:
        cols["heading_deg"] = np.full(n, 45.0)
    elif choice == 3:
        cols["time_s"] = t * 10.0 ** float(rng.choice([-300, -6, 6, 300]))
    elif choice == 4:
        cols["time_s"] = t + 1e15
    elif choice == 5:
        cols["time_s"] = t[::-1].copy()
    elif choice == 6:
        cols["heading_deg"] = np.mod(h, 360.0)
    elif choice == 7:
        cols["rudder_deg"] = r * 1000.0
    elif choice == 8:
        cols["rudder_deg"] = np.full(n, 3.0)
    elif choice == 9:
        cols["time_s"] = t + rng.uniform(-0.3, 0.3, n) * (t[1] - t[0])
    elif choice == 10:
        t[k:] += 50 * (t[1] - t[0])
    elif choice == 11:
        cols["heading_deg"] = h + rng.normal(0, 30, n)
    elif choice == 12:
        t[k] = t[max(k - 1, 0)]
    elif choice == 13:
        cols["heading_deg"] = h * -1.0 + 1e5
    elif choice == 14:
        h[k:] = np.nan
    else:
        cols["rudder_deg"] = r[::-1].copy()
    return f"numeric {choice} at row {k}"


def _render(cols: dict, rng) -> tuple[list[list[str]], str]:
    """Cells of a legal dialect: maybe radians, shuffled or extra columns, quotes, another number format."""
    names = list(cols)
    values = dict(cols)
    notes = []
    if rng.random() < 0.15:
        for base in ("heading", "rudder"):
            values[f"{base}_rad"] = np.deg2rad(values.pop(f"{base}_deg"))
        names = list(values)
        notes.append("rad")
    if rng.random() < 0.15:
        values["notes"] = np.array(["x"] * len(values["time_s"]), dtype=object)
        names.append("notes")
    if rng.random() < 0.2:
        names = list(rng.permutation(names))
        notes.append("shuffled")
    fmt = str(rng.choice(["%.12g", "%r", "%.3f", "%.6e"]))
    quote = rng.random() < 0.05
    table = [[(repr(float(v)) if fmt == "%r" else fmt % v) if not isinstance(v, str) else v
              for v in row] for row in zip(*(values[name] for name in names))]
    rows = [list(names)] + table
    if quote:
        rows = [[f'"{c}"' for c in row] for row in rows]
        notes.append("quoted")
    return rows, ",".join(notes) + f" {fmt}"


def _text(rows: list[list[str]], rng) -> str:
    """One damaging edit of the cells, the lines or the header."""
    n = len(rows)
    if n < 2:  # an earlier edit left only the header (or nothing)
        rows.append(["1", "2", "3"])
        return "one data line added"
    k = int(rng.integers(1, n))
    choice = int(rng.integers(14))
    if choice <= 3:
        j = int(rng.integers(len(rows[k])))
        rows[k][j] = _pick(HOSTILE_CELLS, rng)
        return f"cell {k + 1}:{j + 1} = {rows[k][j][:20]!r}"
    if choice == 4:
        del rows[k]
        return f"drop line {k + 1}"
    if choice == 5:
        rows.insert(k, list(rows[k]))
        return f"duplicate line {k + 1}"
    if choice == 6:
        rows[k] = rows[k] + ["1"] * int(rng.integers(1000, 5000))
        return f"thousands of cells on line {k + 1}"
    if choice == 7:
        rows[k] = rows[k][: int(rng.integers(len(rows[k])))]
        return f"short line {k + 1}"
    if choice == 8:
        rows.insert(k, [_pick(["", "# comment", "#" + "c" * 200_000, ",,,", "   "], rng)])
        return f"blank or comment at {k + 1}"
    if choice == 9:
        j = int(rng.integers(len(rows[0])))
        rows[0][j] = _pick(HEADER_NAMES, rng)
        return f"header cell {j + 1} = {rows[0][j][:20]!r}"
    if choice == 10:
        del rows[0]
        return "no header"
    if choice == 11:
        rows[0] = rows[0] + [f"c{i}" for i in range(int(rng.integers(10, 3000)))]
        return "wide header"
    if choice == 12:
        del rows[int(rng.integers(1, n)):]
        return "truncated rows"
    rows.insert(k, list(rows[0]))
    return f"second header at line {k + 1}"


def _bytes(data: bytes, rng) -> tuple[bytes, str]:
    choice = int(rng.integers(8))
    if choice == 0:
        return data.replace(b"\n", b"\r"), "CR only"
    if choice == 1:
        return data.replace(b"\n", b"\r\n"), "CRLF"
    if choice == 2:
        return data.decode().encode("utf-16"), "UTF-16"
    if choice == 3:
        flipped = bytearray(data)
        for pos in rng.integers(len(data), size=int(rng.integers(1, 20))):
            flipped[pos] = int(rng.integers(256))
        return bytes(flipped), "byte flips"
    if choice == 4:
        return data[: int(rng.integers(len(data) + 1))], "truncated"
    if choice == 5:
        return b"\xef\xbb\xbf" + data, "BOM"
    if choice == 6:
        pos = int(rng.integers(len(data)))
        return data[:pos] + b"\x00" + data[pos:], "NUL"
    return data.replace(b"\n", b"\r", int(rng.integers(1, 50))), "mixed ends"


def case(k: int, seed: int = 0, gentle: bool = False) -> tuple[bytes, str]:
    """(bytes of hostile log ``k``, what was done to it).

    ``gentle`` cases mostly distort the numbers and seldom break the text, so
    that most of them reach the identifiers.
    """
    rng = np.random.default_rng([seed, k, gentle])
    base = base_logs()[int(rng.integers(2))]
    cols = {name: np.array(v, dtype=float) for name, v in base.items()}
    done = []
    if rng.random() < (0.8 if gentle else 0.4):
        done.append(_numeric(cols, rng))
    rows, dialect = _render(cols, rng)
    done.append(dialect)
    for _ in range(int(rng.choice([0, 0, 0, 1] if gentle else [0, 1, 1, 2, 3]))):
        done.append(_text(rows, rng))
    data = ("\n".join(",".join(row) for row in rows) + "\n").encode("utf-8", "surrogatepass")
    if rng.random() < (0.05 if gentle else 0.2):
        data, what = _bytes(data, rng)
        done.append(what)
    return data, "; ".join(done)


_NAMES_PLACE = re.compile(r"\bline \d+|\blines \d+|\bcolumn \S+|file is empty|, over the|cannot read it|"
                          r"is a directory")


def error_line_problems(message: str, prefix: str = "error: ") -> list[str]:
    """What is wrong with an error line (empty when it is one printable line ≤ 300 chars naming a place)."""
    line = prefix + message
    problems = []
    if not line.isprintable():
        problems.append("unprintable characters")
    if len(line) > MAX_ERROR_LINE:
        problems.append(f"{len(line)} characters")
    if not _NAMES_PLACE.search(message):
        problems.append("names no line or column")
    return problems


def check_read(data: bytes) -> str:
    """Read hostile ``data``; returns "ok" or "error"; raises AssertionError on a bad outcome.

    Any exception other than LogFormatError propagates: that is a traceback a user would see.
    """
    try:
        log = read_log_csv(data)
    except LogFormatError as exc:
        problems = error_line_problems(str(exc))
        assert not problems, f"{problems}: {str(exc)[:400]!r}"
        return "error"
    steps = np.diff(log.t)
    assert len(log) >= 200 and np.all(steps > 0) and np.ptp(steps) <= 1e-6 * steps.mean()
    for name in ("heading", "rudder", "rudder_cmd", "heading_set"):
        values = getattr(log, name)
        assert values is None or np.all(np.isfinite(values)), name
    assert np.max(np.abs(log.rudder)) <= np.pi / 2 + 1e-12
    return "ok"


def run_identify(argv: list[str]) -> tuple[int, str, str]:
    """(status, stdout, stderr) of ``python -m workbench *argv`` run in this process."""
    from workbench.cli import commands as cli

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = cli.main(argv)
        except SystemExit as exc:  # argparse
            status = exc.code
    return status, out.getvalue(), err.getvalue()


def check_identify_outcome(status: int, stdout: str, stderr: str) -> str:
    """Assert the CLI's contract: status 0 with strict JSON, or status 2 with one good error line."""
    if status == 0:
        json.loads(stdout, parse_constant=lambda c: (_ for _ in ()).throw(AssertionError(f"{c} in JSON")))
        return "ok"
    assert status == 2, f"status {status}: {stderr[:400]!r}"
    assert stderr.startswith("error: ") and stderr.count("\n") == 1, repr(stderr[:400])
    line = stderr.rstrip("\n")
    assert line.isprintable() and len(line) <= MAX_ERROR_LINE, repr(line[:400])
    return "error"


def main(n: int, seed: int = 0) -> int:
    """The long run: ``n`` cases through read_log_csv, timing each."""
    started = time.perf_counter()
    failures, outcomes, slowest = [], {"ok": 0, "error": 0}, []
    for k in range(n):
        data, what = case(k, seed)
        t0 = time.perf_counter()
        try:
            outcomes[check_read(data)] += 1
        except Exception as exc:  # noqa: BLE001 - the report lists every kind
            failures.append((k, what, f"{type(exc).__name__}: {str(exc)[:200]}"))
        slowest.append((time.perf_counter() - t0, k, what))
    slowest.sort(reverse=True)
    reading = sum(seconds for seconds, _, _ in slowest)
    print(f"{n} cases (seed {seed}) in {time.perf_counter() - started:.1f} s ({reading:.1f} s reading them): "
          f"{outcomes['ok']} read, "
          f"{outcomes['error']} refused with a good message, {len(failures)} failures")
    for k, what, message in failures[:30]:
        print(f"  case {k} [{what}]: {message}")
    for seconds, k, what in slowest[:5]:
        print(f"  slow: case {k} {seconds:.3f} s [{what}]")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 2000, int(sys.argv[2]) if len(sys.argv) > 2 else 0))
