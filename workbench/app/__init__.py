"""The browser workbench: a viser server with a 3D vessel, live controls and plots, and Identify.

Thin shell over the numerical core: each browser tab gets a
:class:`~workbench.app.session.Session` that wires GUI handles to the
simulator, observers and identifiers, and owns the threads that drive them.

* :func:`serve` — start the server (``python -m workbench``).
* :mod:`workbench.bench.browser` — ``run()`` measures the page in headless Chromium
  (``python -m workbench bench --browser``).
"""

from __future__ import annotations


def serve(host: str = "127.0.0.1", port: int = 8080, vessel: str = "cargo", block: bool = True, **options):
    """Start the workbench; see :func:`workbench.app.server.serve`."""
    from workbench.app.server import serve as _serve

    return _serve(host=host, port=port, vessel=vessel, block=block, **options)


__all__ = ["serve"]
