"""The command line's argument checks: every option a user types is refused in one line when out of range.

Types for argparse (finite numbers, the open unit interval of the training
fraction, the ESO bandwidth range, ports, hosts), the parser whose usage
errors are one ``error: ...`` line, and the checks that need the log first
(the training split must leave samples to fit and to validate).
"""

from __future__ import annotations

import argparse
import os
import sys

from workbench.data.checks import finite, positive
from workbench.errors import InvalidParametersError, one_line

#: Fewest samples the fit and the validation part of a log may each have.
MIN_TRAIN_SAMPLES = 100
MIN_VALIDATION_SAMPLES = 50
#: ESO bandwidths accepted by ``--omega0``, rad/s.
OMEGA0_RANGE = (0.01, 1.0e4)


class Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one ``error: ...`` line (and where help is), status 2."""

    def error(self, message):
        print(f"error: {one_line(f'{message} (see {self.prog} --help)')}", file=sys.stderr)
        raise SystemExit(2)


def _checked(check, what: str, text: str, *args) -> float:
    """``text`` as a number that passes ``check`` (of :mod:`workbench.data.checks`), else argparse's error."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    try:
        return check(what, value, *args)
    except InvalidParametersError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _finite_float(text: str) -> float:
    return _checked(finite, "the value", text)


def train_fraction(text: str) -> float:
    value = _finite_float(text)
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"must be between 0 and 1 (both excluded: the rest of the log "
                                         f"validates the fit), got {text!r}")
    return value


def omega0(text: str) -> float:
    value = _finite_float(text)
    lo, hi = OMEGA0_RANGE
    if not lo <= value <= hi:
        raise argparse.ArgumentTypeError(f"ESO bandwidth must be {lo:g}–{hi:g} rad/s, got {text!r}")
    return value


def positive_seconds(text: str) -> float:
    return _checked(positive, "the time", text, "s")


def port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"a port is 0–65535, got {text!r}")
    return value


def host(text: str) -> str:
    import socket

    try:
        socket.getaddrinfo(text, None)
    except (OSError, UnicodeError):
        raise argparse.ArgumentTypeError(f"not an address or a known host name: {text!r}") from None
    return text


def check_train_split(n_samples: int, train_fraction: float) -> None:
    """Refuse a ``--train-fraction`` that leaves too few samples to fit or to validate."""
    from workbench.data.records import split_index

    n_train = split_index(n_samples, train_fraction)
    n_validation = n_samples - n_train
    if n_train < MIN_TRAIN_SAMPLES or n_validation < MIN_VALIDATION_SAMPLES:
        raise InvalidParametersError(
            f"--train-fraction {train_fraction:g} splits the log's {n_samples} samples into {n_train} to fit "
            f"and {n_validation} to validate; at least {MIN_TRAIN_SAMPLES} to fit and {MIN_VALIDATION_SAMPLES} "
            "to validate are needed")


def quiet_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush cannot fail a second time."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def positive_count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text!r}")
    return value


def scheduler_address(text: str) -> str:
    from workbench.studies.cluster import check_scheduler_address

    try:
        return check_scheduler_address(text)
    except InvalidParametersError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def cluster_options(parser) -> None:
    """``--workers`` / ``--scheduler``: run the work as Dask tasks (the optional extra ``distributed``)."""
    group = parser.add_argument_group("on a Dask cluster (pip install -e '.[distributed]')")
    where = group.add_mutually_exclusive_group()
    where.add_argument("--workers", type=positive_count, default=None, metavar="N",
                       help="start a local Dask cluster of N worker processes")
    where.add_argument("--scheduler", type=scheduler_address, default=None, metavar="tcp://HOST:PORT",
                       help="send the work to an existing Dask scheduler (its workers need workbench installed)")
