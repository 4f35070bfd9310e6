"""What a log file says of itself: the recording's metadata as one comment line of its CSV.

A log the workbench writes (``simulate --out``, the page's download, a
closed tab's or a killed server's recording) ends with one line::

    # nomoto-workbench log metadata: {"vessel": "...", "gear_limits": {...}, ...}

so the file carries what the recording ran: the vessel and its parameters,
the excitation, the sensor and its σψ, the rudder gear's limits and time
constant (``T_m_s``) and, for a recording with several parts, where each began. :func:`read_log_csv
<workbench.data.logio.read_log_csv>` reads it back, so identifying the file
(on the command line or uploaded to the page) uses the same gear as
identifying the recording in memory: one ship, however it travelled.

The line comes last because readers that take the first line as column
names (``np.genfromtxt(names=True)``, spreadsheets) would otherwise take it
for the header; readers that skip ``#`` lines skip it. Only
:data:`RECORDING_KEYS` travel: the keys identification adds to its own
copies (decimation, the chosen rudder input) never come back from a file.
A line that is not valid, or states an impossible gear or sensor, is refused
with the line's number, as any other bad cell of a log.
"""

from __future__ import annotations

import json
import math

from workbench.data.jsonsafe import to_jsonable
from workbench.errors import LogFormatError

#: Start of the metadata line.
PREFIX = "# nomoto-workbench log metadata: "
#: The keys a file carries: what the recording ran, never what an identifier added.
RECORDING_KEYS = ("source", "vessel", "params", "excitation", "sensor", "sensor_description",
                  "heading_sigma_deg", "heading_wrapped", "limits", "gear_limits", "T_m_s", "hull", "segments")
#: Longest metadata line read, characters (a recording's is well under 2 000).
MAX_LINE = 100_000


def metadata_line(meta: dict | None) -> str:
    """The comment line stating ``meta``'s :data:`RECORDING_KEYS`, or "" when it states none."""
    kept = {key: meta[key] for key in RECORDING_KEYS if isinstance(meta, dict) and key in meta}
    if not kept:
        return ""
    value, _ = to_jsonable(kept)  # an infinite angle limit is written null: "no angle limit"
    return PREFIX + json.dumps(value, ensure_ascii=False, separators=(", ", ": ")) + "\n"


def is_metadata_line(line: str) -> bool:
    return line.startswith(PREFIX)


def read_metadata(line: str, number: int, where: str) -> dict:
    """The metadata of a :func:`metadata_line` (line ``number`` of ``where``), checked.

    The file's own ``source`` comes back as ``log_source`` (the reader's ``source`` says where the
    file was read from). Raises :class:`~workbench.errors.LogFormatError`.
    """
    def refuse(why: str):
        raise LogFormatError(f"{where}: line {number}: the workbench metadata {why}")

    if len(line) > MAX_LINE:
        refuse(f"is {len(line)} characters long, over {MAX_LINE}")
    try:
        given = json.loads(line[len(PREFIX):])
    except ValueError as exc:
        refuse(f"is not valid JSON ({getattr(exc, 'msg', exc)}, column {getattr(exc, 'colno', 0) + len(PREFIX)})")
    if not isinstance(given, dict):
        refuse("is not a JSON object")
    meta = {key: given[key] for key in RECORDING_KEYS if key in given}
    if "source" in meta:
        meta["log_source"] = meta.pop("source")
    gear = meta.get("gear_limits")
    if gear is not None:
        if not isinstance(gear, dict) or not _positive(gear.get("max_rate_deg_s")):
            refuse("gives gear_limits without a positive max_rate_deg_s")
        angle = gear.get("max_angle_deg")
        if angle is not None and not _positive(angle):
            refuse(f"gives gear_limits with max_angle_deg {angle!r}; a positive number, or null for none")
        meta["gear_limits"] = {"max_angle_deg": math.inf if angle is None else float(angle),
                               "max_rate_deg_s": float(gear["max_rate_deg_s"])}
    if meta.get("T_m_s") is not None and not _positive(meta["T_m_s"]):
        refuse(f"gives T_m_s {meta['T_m_s']!r}; a positive number of seconds, or null")
    sigma = meta.get("heading_sigma_deg")
    if sigma is not None and not (_number(sigma) and sigma >= 0):
        refuse(f"gives heading_sigma_deg {sigma!r}; a number ≥ 0, or null")
    for key in ("vessel", "limits", "sensor_description", "excitation", "hull"):
        if key in meta and not isinstance(meta[key], str):
            refuse(f"gives {key} as {type(meta[key]).__name__}; text expected")
    return meta


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _positive(value) -> bool:
    return _number(value) and value > 0
