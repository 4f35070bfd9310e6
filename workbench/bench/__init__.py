"""Every benchmark, none inside the core modules (``python -m workbench bench``).

* ``speed`` — the numerical core, as ratios against baselines run in the same process
* ``browser`` — the page in headless Chromium (``--browser``)
* ``tabs`` — many tabs at once (``--browser --tabs N``)
"""
