"""Valid JSON from any result: NaN and infinities become ``null`` with the reason beside them.

``json.dumps`` writes ``NaN`` and ``Infinity``, which no strict JSON parser
(browsers' ``JSON.parse``, ``jq``) accepts. :func:`dumps` writes ``null``
instead and, when the top level is an object, lists under
``"non_finite"`` where each one was and what it held, e.g.
``{"ci95.T2[1]": "Infinity"}``, so nothing is lost silently. numpy arrays
and scalars, tuples, paths and objects with a ``to_dict()`` method are
converted on the way.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
import os

import numpy as np

#: Key under which :func:`dumps` lists the values it replaced by null.
NON_FINITE_KEY = "non_finite"


def to_jsonable(obj, explain=None) -> tuple[object, dict[str, str]]:
    """(``obj`` as plain JSON types with non-finite floats as None, {path: what was there}).

    ``explain(path, value)``, when given, adds why: the entry reads ``"NaN: <why>"``.
    """
    replaced: dict[str, str] = {}
    value = _convert(obj, "", replaced)
    if explain is not None:
        replaced = {path: f"{what}: {explain(path, float(what.replace('Infinity', 'inf')))}"
                    for path, what in replaced.items()}
    return value, replaced


def dumps(obj, *, indent: int | None = 2) -> str:
    """``obj`` as strict JSON text (never ``NaN`` / ``Infinity``); see the module docstring."""
    value, replaced = to_jsonable(obj)
    if replaced and isinstance(value, dict):
        value[NON_FINITE_KEY] = replaced
    return json.dumps(value, indent=indent, allow_nan=False)


def _child(path: str, key) -> str:
    return f"{path}[{key}]" if isinstance(key, int) else f"{path}.{key}" if path else str(key)


def _convert(obj, path: str, replaced: dict[str, str]):
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        if math.isfinite(value):
            return value
        replaced[path or "value"] = "NaN" if math.isnan(value) else "Infinity" if value > 0 else "-Infinity"
        return None
    if isinstance(obj, (complex, np.complexfloating)):
        return {"re": _convert(obj.real, _child(path, "re"), replaced),
                "im": _convert(obj.imag, _child(path, "im"), replaced)}
    if isinstance(obj, dict):
        return {str(k): _convert(v, _child(path, str(k)), replaced) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return _convert(obj.tolist(), path, replaced)
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [_convert(v, _child(path, i), replaced) for i, v in enumerate(obj)]
    if hasattr(obj, "to_dict") and callable(obj.to_dict):
        return _convert(obj.to_dict(), path, replaced)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return _convert(dataclasses.asdict(obj), path, replaced)
    if isinstance(obj, enum.Enum):
        return _convert(obj.value, path, replaced)
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return str(obj)
