"""The ship: one :class:`~workbench.ship.fleet.Vessel` record and the physics of its steering loop.

* ``fleet`` — the vessel record (Nomoto parameters, particulars, gear, look), built once per preset;
  ``vessel_named`` is the only lookup by name
* ``vessels`` — the Nomoto parameters (Table 3) and particulars the records are built from
* ``model`` — Eq. 1, 3, 5: the one home of the transfer function, state space, poles and stability limit
* ``autopilot`` — the article's P controller (Eq. 5) and PD / PID
* ``gear`` — the steering gear: angle and rate limits, the article's lag or a rate-limited servo (Eq. 3)
* ``mariner`` — the Mariner class ship as a 3-DOF manoeuvring model (Chislett & Strøm-Tejsen 1965)
* ``speed`` — the model at another speed, K′ = K·L/U and T′ = T·U/L held
* ``environment`` — wind, current and waves on the heading
* ``sensors`` — what the gyro compass and rudder indicator record
* ``kinematics`` — where the ship is, from heading and speed
* ``mmg`` — a real hull in 3 DOF (surge, sway, yaw): the KVLCC2 by the MMG standard method
"""
