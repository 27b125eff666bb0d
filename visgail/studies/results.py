"""What every study returns: JSON-ready dicts, sized by a named budget.

``visgail.studies.sweep`` caches each (variant, seed) result as JSON text, so a study's
result must survive ``json.dumps(..., allow_nan=False)``: ``jsonable`` makes it so.
``choose_budget`` resolves a budget name (``"full"``, ``"quick"``) against a study's table.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def choose_budget(budget: Any, table: dict[str, Any]) -> Any:
    """``table[budget]`` for a budget name, or ``budget`` itself when it is already one of
    the table's budget dataclasses; anything else raises a ``ValueError`` naming the choices."""
    kinds = tuple({type(v) for v in table.values()})
    if isinstance(budget, kinds):
        return budget
    if budget not in table:
        raise ValueError(f"unknown budget {budget!r}: choose one of {list(table)} (or pass a budget dataclass)")
    return table[budget]


def jsonable(value: Any) -> Any:
    """``value`` with numpy arrays and scalars as Python lists and numbers, tuples as
    lists and non-finite floats (NaN: e.g. a cosine mean over 0 cells) as ``None``, so
    that ``json.dumps(..., allow_nan=False)`` accepts it."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if value is None or isinstance(value, str):
        return value
    raise TypeError(f"cannot make a {type(value).__name__} JSON-ready")
