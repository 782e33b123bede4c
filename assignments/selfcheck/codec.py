"""JSON for the values the self-checks store: tuples, dicts with tuple keys, numpy arrays.

JSON has no tuples, no non-string keys and no arrays of a dtype, so they are tagged::

    (1, 3)               -> {"tuple": [1, 3]}
    {("C", "east"): 4.0} -> {"dict": [[{"tuple": ["C", "east"]}, 4.0]]}
    np.array([1., 2.])   -> {"ndarray": [1.0, 2.0], "dtype": "float64"}

Floats round-trip exactly (Python writes the shortest repr that reads back the same).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["decode", "encode"]


def encode(x: Any, sort_keys: bool = False) -> Any:
    """A JSON-serialisable form of ``x``; ``sort_keys`` orders dicts by ``repr`` of the key
    (so that a dict built from a set comes out the same in every run)."""
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, int | np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        return float(x)
    if x is None or isinstance(x, str):
        return x
    if isinstance(x, np.ndarray):
        return {"ndarray": x.tolist(), "dtype": str(x.dtype)}
    if isinstance(x, tuple):
        return {"tuple": [encode(v, sort_keys) for v in x]}
    if isinstance(x, list):
        return [encode(v, sort_keys) for v in x]
    if isinstance(x, Mapping):
        items = sorted(x.items(), key=lambda kv: repr(kv[0])) if sort_keys else x.items()
        return {"dict": [[encode(k, sort_keys), encode(v, sort_keys)] for k, v in items]}
    raise TypeError(f"cannot store a {type(x).__name__} in the self-check data: {x!r}")


def decode(x: Any) -> Any:
    """The value :func:`encode` was given."""
    if isinstance(x, list):
        return [decode(v) for v in x]
    if isinstance(x, dict):
        if "ndarray" in x:
            return np.array(x["ndarray"], dtype=x["dtype"])
        if "tuple" in x:
            return tuple(decode(v) for v in x["tuple"])
        if "dict" in x:
            return {_hashable(decode(k)): decode(v) for k, v in x["dict"]}
        raise ValueError(f"unknown tag in the self-check data: {sorted(x)}")
    return x


def _hashable(key: Any) -> Any:
    return tuple(_hashable(k) for k in key) if isinstance(key, list | tuple) else key
