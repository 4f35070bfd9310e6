"""The command line: ``python -m workbench [serve|reproduce|simulate|identify|compare|bench]``.

* ``commands`` — the sub-commands and :func:`~workbench.cli.commands.main`
* ``simulate`` — the body of ``simulate`` (Nomoto presets, gear, speed, manoeuvres; the mariner's 3-DOF hull)
* ``studies`` — ``identify`` (one log, or a table of many) and ``compare``, in process or on a Dask cluster
* ``args`` — every option a user types, checked and refused in one line when out of range
"""
