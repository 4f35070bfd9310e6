"""A small simulated fleet: heading/rudder logs of the patrol boat at 10 Hz, one noise seed each.

``write_fleet(folder, n)`` writes ``fleet-000.csv`` … with the multisine set-point and
0.1° sensor noise (seed k for log k), so every log is identifiable and different.
Run ``python tests/fleet_logs.py FOLDER N [MINUTES]`` to write the
fleet the batch-speed measurement in the README uses (100 logs of 20 min).
"""

from __future__ import annotations

import sys
from pathlib import Path
from workbench.ship.fleet import vessel_named


def write_fleet(folder, n: int, minutes: float = 3.0, dt: float = 0.1, vessel: str = "patrol") -> list[Path]:
    from workbench.data.logio import write_log_csv
    from workbench.experiments import excitation
    from workbench.ship.sensors import SensorModel

    from workbench.simulation import run as simulation

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    params = vessel_named(vessel).params
    paths = []
    for k in range(n):
        exc = excitation.from_name("multisine", params, seed=k)
        sensor = SensorModel(heading_sigma_deg=0.1, rudder_sigma_deg=0.1, seed=1000 + k)
        _, log = simulation.run(params, exc, 60.0 * minutes, dt, sensor=sensor)
        path = folder / f"fleet-{k:03d}.csv"
        write_log_csv(log, path)
        paths.append(path)
    return paths


if __name__ == "__main__":
    folder, n = sys.argv[1], int(sys.argv[2])
    minutes = float(sys.argv[3]) if len(sys.argv) > 3 else 20.0
    print(f"wrote {len(write_fleet(folder, n, minutes))} logs of {minutes:g} min to {folder}")
