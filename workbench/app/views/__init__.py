"""What a tab shows: the chart panel's tabs, the live plots and the 3D scene.

* ``page`` — everything a tab shows, pushed from plain data
* ``layout`` — controls right, charts left, the 3D view between
* ``plots`` — the uPlot chart primitive and the Motion charts
* ``scene`` — the vessel on the water, its trail, set-point and north
* ``teaching`` — the Loop and Ship tabs
* ``observer``, ``manoeuvre``, ``validation`` — the Estimates, manoeuvre and Validation views
"""
