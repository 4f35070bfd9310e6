"""Exception types raised by the numerical core.

Every error a user can cause has its own type and a message that names the
problem (a column, a line, a pole), so the CLI and the app can show it as it
is instead of a traceback.
"""

from __future__ import annotations


class WorkbenchError(Exception):
    """Base class of every error the workbench reports to a user."""


class UnstableParametersError(WorkbenchError):
    """The closed loop (or the plant, where required) has a pole in the right half plane."""

    def __init__(self, message: str, poles=None):
        super().__init__(message)
        self.poles = poles


class InvalidParametersError(WorkbenchError):
    """A parameter is outside its physical domain (e.g. a non-positive time constant)."""


class LogFormatError(WorkbenchError):
    """A heading/rudder log is malformed: missing column, bad cell, NaN, time not increasing."""


class NotIdentifiableError(WorkbenchError):
    """The data do not determine a real second-order Nomoto model.

    Raised for logs without excitation, ill-conditioned regressions, and
    regression coefficients that map to complex or negative time constants.
    """
