"""The stored expected results of the public cases (``public_expected.json``).

The file is generated from the reference by ``python -m grader build-selfcheck``
(a test fails when it is stale); it holds the results of the *public* cases only,
keyed ``"<question id>::<case name>"`` (and ``"...::<mistake>"`` for the result of a
known mistake a case recognises), and the digests of the numeric answers.  The
inputs of every case are in :mod:`assignments.selfcheck.cases`, in plain sight.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any

from assignments.selfcheck.codec import decode

__all__ = ["EXPECTED_PATH", "load_answer_digests", "load_expected"]

EXPECTED_PATH = Path(__file__).with_name("public_expected.json")


@functools.cache
def _raw() -> dict[str, Any]:
    if not EXPECTED_PATH.exists():
        return {}
    return json.loads(EXPECTED_PATH.read_text(encoding="utf-8"))


@functools.cache
def _load() -> dict[str, Any]:
    return {key: decode(value) for key, value in _raw().get("expected", {}).items()}


def load_answer_digests() -> dict[str, frozenset[str]]:
    """Answer question id -> the digests of the values within the grader's tolerance
    (:mod:`assignments.selfcheck.answers`); empty if the file was never generated."""
    return {qid: frozenset(d) for qid, d in _raw().get("answers", {}).items()}


def load_expected() -> dict[str, Any]:
    """Case key -> expected (selected) result; empty if the file was never generated."""
    return _load()
