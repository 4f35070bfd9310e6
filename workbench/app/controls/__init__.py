"""The control panel of a tab: the handles, and which handle sets which setting.

* ``panel`` — every handle, laid out as the page shows it
* ``steering`` — the steering physics' controls (gear, autopilot, sea and wind)
* ``binding`` — controls → settings, and what a change rebuilds
* ``lessons`` — the Observer tab's ω0 and the scenario presets
* ``staging`` — the control panel first, the charts and 3D view once the page has drawn it
"""
