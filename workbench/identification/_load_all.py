"""Imports every identifier module so that each registers itself."""

from . import article  # noqa: F401
from . import consistent  # noqa: F401
