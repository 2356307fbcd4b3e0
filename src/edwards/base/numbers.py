"""The one rule "a finite number or None": every stage that treats NaN, inf, None and a bool
alike as "no number" asks :func:`finite`; :func:`json_number` is the rule of a JSON leaf (an
int stays an int, a bool a bool), used by :func:`edwards.report.model.to_json`."""

from __future__ import annotations

import math
import numbers

import numpy as np


def finite(v) -> float | None:
    """``float(v)`` when ``v`` is a finite real number (Python or numpy), else None (None,
    NaN, +-inf, a bool, a string)."""
    if v is None or isinstance(v, (bool, str, np.bool_)):
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def json_number(v):
    """A JSON leaf of a number: a bool (Python or numpy) as bool, an integer as int, a finite
    real as float, a non-finite real as None; anything else unchanged."""
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, numbers.Integral):
        return int(v)
    if isinstance(v, numbers.Real):
        return finite(v)
    return v
