"""Exception types raised by the numerical core, and the quoting of what they echo.

Every error a user can cause has its own type and a message that names the
problem (a column, a line, a pole), so the CLI and the app can show it as it
is instead of a traceback. Text that comes from a file or a client is shown
through :func:`quoted`, and a whole message through :func:`one_line`, so an
error is always one printable line of bounded length whatever the input held
(newlines, terminal escape codes, megabyte-long cells).
"""

from __future__ import annotations

#: Longest error line the CLI prints, ``error: `` included.
MAX_ERROR_LINE = 300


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


class LogFileError(LogFormatError):
    """The log's file itself is the problem, not its content: missing, a directory,
    unreadable, unwritable or over the size limit."""


class NotIdentifiableError(WorkbenchError):
    """The data do not determine a real second-order Nomoto model.

    Raised for logs without excitation, ill-conditioned regressions, and
    regression coefficients that map to complex or negative time constants.
    """


def quoted(text, limit: int = 40) -> str:
    """``text`` as a quoted, escaped literal of at most about ``limit`` characters.

    Like ``repr``: control characters, newlines and escape codes come out as
    ``\\n``, ``\\x1b``; a longer text is cut and says how long it was, so a
    128 KB cell cannot flood an error line.
    """
    text = str(text)
    if len(text) <= limit:
        return repr(text)
    return f"{text[:limit]!r}… ({len(text)} characters)"


def shown_name(name, limit: int = 80) -> str:
    """A file name for a message: as it is when plain, escaped and quoted as ``repr`` would when not.

    A longer name keeps its end (the file's own name and the folders nearest it, what tells one
    log from another) after an ellipsis; an escaped one also says how long it was.
    """
    name = str(name)
    plain = name.isprintable() and "'" not in name
    if len(name) <= limit:
        return name if plain else repr(name)
    tail = name[-(limit - 1):]
    return "…" + tail if plain else f"…{tail!r} ({len(name)} characters)"


def one_line(message, limit: int = MAX_ERROR_LINE - len("error: ")) -> str:
    """``message`` as one printable line of at most ``limit`` characters.

    The last line of defence for messages that did not quote what they echo:
    anything unprintable is escaped as ``repr`` would, and a long message is
    cut with an ellipsis.
    """
    message = str(message)
    if not message.isprintable():
        message = "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)
    if len(message) > limit:
        message = message[: limit - 1] + "…"
    return message
