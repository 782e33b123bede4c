"""Extractions made once per process: the same cells with the same graded names.

Guards the grader's CPU: the grading, the kept code (:mod:`.kept`) and a later
notebook's callees (:mod:`.graded_callees`) read one notebook three times, and
extracting it (IPython's reading of every cell, the syntax trees, what each
graded name needs) is most of what the grader's own process spends on a
notebook.  An extraction depends on the cells' types and sources and on the
graded names only, so those, digested, are its key; it is shared, so its readers
never change it.  A notebook of another shape is extracted every time.
"""

from __future__ import annotations

import collections
import hashlib
from collections.abc import Callable
from typing import Any

#: the extractions made last in this process, by what they are made of
_MADE: collections.OrderedDict[str, Any] = collections.OrderedDict()
#: how many :data:`_MADE` holds: a student's six notebooks, each read for its grading,
#: its kept code and the callees of later notebooks, with room to spare
MADE_KEPT = 24


def made_of(nb: Any, graded: list[str] | None) -> str | None:
    """What an extraction depends on, digested: each cell's type and source, in order,
    and the graded names (None: a notebook of another shape, not remembered)."""
    cells = nb.get("cells", []) if isinstance(nb, dict) else None
    if not isinstance(cells, list):
        return None
    h = hashlib.sha256(repr(None if graded is None else sorted(graded)).encode())
    for cell in cells:
        if not isinstance(cell, dict):
            return None
        h.update(repr((cell.get("cell_type"), cell.get("source"))).encode("utf-8", "replace"))
    return h.hexdigest()


def extraction(make: Callable[[Any, list[str] | None], Any], nb: Any, graded: list[str] | None):
    """``make(nb, graded)``, or what it returned for the same cells and names before."""
    key = made_of(nb, graded)
    if key is not None and key in _MADE:
        _MADE.move_to_end(key)
        return _MADE[key]
    result = make(nb, graded)
    if key is not None:
        _MADE[key] = result
        while len(_MADE) > MADE_KEPT:
            _MADE.popitem(last=False)
    return result
