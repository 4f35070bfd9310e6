"""Nomoto Workbench: ship heading dynamics, extended state observers and identification.

The numerical core (``vessels``, ``model``, ``excitation``, ``simulation``,
``observers``, ``identification``, ``metrics``) is plain numpy/scipy and knows
nothing of the browser; ``workbench.app`` wires it to a viser server.
"""

__version__ = "0.1.0"
