"""The tables of a watched call: a digest of each one passed, and what the call changed.

An update rule such as ``q_learning_update(Q, s, a, r, s_next, ...)`` is called once
per step of a run with the whole table ``Q``: its values at every call would fill the
record's budget within a few hundred steps.  So a 2-D numeric array among the
arguments (:func:`is_table`) is recorded as ``{"__table__": digest}`` (:func:`digest`:
its shape and values, so that the grader, which knows which table a correct caller
passes at each step, computes the same digest of its own) and, after the call, the
entries the call changed in it, ``"changed": [[flat index, new value], ...]``.  A
result that is one of those arrays is ``{"__same__": i}`` (the very object passed as
argument ``i``); a new array of the shape of argument ``i`` is ``{"__table__": digest,
"from": i, "changed": ...}`` (where it differs from argument ``i`` as it was passed).
Plain data, what the worker observed; the grader reads it in
:mod:`grader.engine.judge.specs.callee_tables`.
"""

from __future__ import annotations

import zlib

from .encoding import _ISFINITE, encode

TABLE, SAME, FROM, CHANGED = "__table__", "__same__", "from", "changed"

_NDARRAY = _F64 = None
#: the checksum of each table shape seen, the start of its digest (a few shapes a run)
_SHAPE_START: dict[tuple, int] = {}


def bind() -> None:
    """Bind numpy's names here now: the worker calls it before any student code runs
    (which may patch numpy's names); not at import, since a worker started without the
    zygote imports this module before its ``sys.path`` can reach numpy."""
    global _NDARRAY, _F64
    import numpy as np

    _NDARRAY, _F64 = np.ndarray, np.dtype(np.float64)


def is_table(x) -> bool:
    """A 2-D array of numbers (what a table of values or of counts is)."""
    if _NDARRAY is None:
        bind()
    return type(x) is _NDARRAY and x.ndim == 2 and x.dtype.kind in "iuf" and x.size > 0


def digest(x) -> str:
    """The shape and float64 values of a table (``-0.0`` as ``0.0``), as two 32-bit
    checksums of their bytes (a call a step: it must cost next to nothing; the digest
    only tells the grader whether a caller passed the table it expects, never why)."""
    if _F64 is None:
        bind()
    a = (x if x.dtype == _F64 else x.astype(_F64)) + 0.0
    start = _SHAPE_START.get(a.shape)
    if start is None:
        start = zlib.crc32(repr(a.shape).encode())
        if len(_SHAPE_START) < 64:
            _SHAPE_START[a.shape] = start
    data = a.tobytes()  # in C order, whatever the array's
    return f"{zlib.crc32(data, start):08x}{zlib.adler32(data):08x}"


def _changes(before, after) -> list:
    flat = after.ravel()
    where = (before.ravel() != flat).nonzero()[0]  # (methods: no wrapper of numpy's)
    if not where.size:
        return []
    out = []
    for i, v in zip(where.tolist(), flat[where].tolist(), strict=True):
        v = float(v)
        out.append([i, v if _ISFINITE(v) else encode(v)])
    return out


def _size(changed: list | None) -> int:
    """At least the characters of ``changed`` as JSON (a finite float's repr is its JSON;
    other values are tagged, about 30 characters)."""
    if changed is None:
        return 4
    return 2 + sum(
        len(repr(i)) + (len(repr(v)) if type(v) is float else 30) + 6 for i, v in changed
    )


def tables_of(args: tuple):
    """The :class:`Tables` of a call's arguments, or None when it passes no table (most
    calls: a row, a number; checked without a call per argument)."""
    if _NDARRAY is None:
        bind()
    for a in args:
        if type(a) is _NDARRAY and a.ndim == 2:
            return Tables(args)
    return None


class Tables:
    """The tables among one call's arguments, held as they were passed."""

    def __init__(self, args: tuple):
        self.held = [
            (i, a, a.copy(), {TABLE: digest(a)}) for i, a in enumerate(args) if is_table(a)
        ]

    def marks(self) -> dict[int, dict]:
        """Argument index -> what the record shows for it (filled in by :meth:`after`)."""
        return {i: mark for i, _a, _b, mark in self.held}

    def after(self, result) -> tuple[dict | None, int]:
        """Record what the call changed in each table; the result's record when it is
        one of them or a table of the same shape (else None), and the characters added."""
        size = 0
        for _i, a, before, mark in self.held:
            # (an array resized in place: its changes cannot be told)
            mark[CHANGED] = _changes(before, a) if a.shape == before.shape else None
            size += _size(mark[CHANGED]) + 13
        for i, a, _before, _mark in self.held:
            if result is a:
                return {SAME: i}, size + 16
        if is_table(result):
            for i, _a, before, _mark in self.held:
                if result.shape == before.shape:
                    changed = _changes(before, result)
                    value = {TABLE: digest(result), FROM: i, CHANGED: changed}
                    return value, size + 50 + _size(changed)
        return None, size
