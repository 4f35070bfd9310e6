"""What a tab's recording says of itself, in one place for every way it leaves the tab.

The Identify job, the page's CSV download, the CSV a closing tab saves and
the one a later server recovers from a killed server's row file all state
the same thing (:func:`recording_meta`): the vessel and the plant it ran,
the excitation, the sensor with its true σψ, the rudder gear as the
simulator ran it, and where each part of the recording began. The CSV
carries it (:mod:`workbench.data.logmeta`), so the command-line
``identify`` of a downloaded or saved recording models the same gear as
the page's Identify of the recording itself.
"""

from __future__ import annotations

from dataclasses import asdict

from workbench.ship.gear import gear_meta, gear_params

#: ``source`` of a recording a later server recovered from its row file.
RECOVERED_SOURCE = "workbench recording, recovered after its server stopped"


def recording_meta(live, settings, start: int = 0) -> dict:
    """The metadata of ``live``'s recording from sample ``start`` on (call under the session lock).

    ``live``: a :class:`~workbench.app.state.live.LiveLoop`; ``settings``: the tab's
    :class:`~workbench.app.state.settings.Settings`. The plant, sensor and gear are those
    in force now, which is the last part's; ``segments`` lists every part the samples span
    (its first time and what changed), so a reader of a log spanning several sees it.
    """
    params, limits = live.params, settings.limits()
    # the sensor's fields, as sensors.measure writes them for a simulated log: readers of the
    # recording get the true σψ/σδ, not a sentence to parse
    sensor = settings.sensor()
    record = live.record
    t = record.column("t")
    # the parts the samples from `start` on span (segment starts index the samples in memory)
    parts = [s for i, s in enumerate(record.segments) if s.start < len(t) and (
        s.start >= start or i + 1 == len(record.segments) or record.segments[i + 1].start > start)]
    segments = [{"t_s": s.t_s if s.start >= start else float(t[start]), "label": s.label} for s in parts]
    return {"source": "workbench recording", "vessel": params.name, "params": params.as_dict(),
            "excitation": live.excitation.describe(), "sensor": asdict(sensor),
            "sensor_description": sensor.describe(), "heading_sigma_deg": settings.heading_noise_deg,
            # the gear the recording ran, as simulation.run states it: identify models the same one
            **gear_meta(limits, gear_params(params, limits).T_m), "segments": segments}
