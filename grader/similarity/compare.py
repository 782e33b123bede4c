"""A class compared, function by function: corpus -> fingerprints -> scores -> flags."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from grader.similarity.corpus import (
    FUNCTION_QIDS,
    Code,
    load_class,
    reference_code,
    template_hashes,
)
from grader.similarity.flag import FunctionFlags, flag_function
from grader.similarity.score import score_function


@dataclass
class Comparison:
    """Every graded function's flags, and whose code could not be compared."""

    functions: list[FunctionFlags] = field(default_factory=list)
    missing: dict[str, list[str]] = field(default_factory=dict)  #: OUT -> students
    cohorts: list[str] = field(default_factory=list)  #: the earlier classes' names

    @property
    def flagged_pairs(self) -> int:
        return sum(len(f.pairs) for f in self.functions)

    @property
    def reference_matches(self) -> int:
        return sum(len(f.reference) for f in self.functions)

    @property
    def clusters(self) -> int:
        return sum(len(f.clusters) for f in self.functions)


def compare_codes(codes: Iterable[Code], *, with_reference: bool = True) -> Comparison:
    """Compare ``codes`` (everyone's, every function's) per function, each also
    against the hidden reference (unless ``with_reference`` is false)."""
    by_qid: dict[str, list[Code]] = {}
    for c in codes:
        by_qid.setdefault(c.qid, []).append(c)
    refs = reference_code() if with_reference else {}
    result = Comparison()
    for qid in FUNCTION_QIDS:
        if qid not in by_qid:
            continue
        topic = qid.split(".", 1)[0]
        fs = score_function(qid, by_qid[qid], refs.get(qid), template_hashes(topic))
        result.functions.append(flag_function(fs))
    return result


def compare_class(out: str | Path, against: Iterable[str | Path] = ()) -> Comparison:
    """The graded class in ``out``, with the earlier graded classes ``against``."""
    codes, missing = load_class(out)
    earlier: list[str] = []
    missing_by_out = {str(out): missing} if missing else {}
    for other in against:
        name = Path(other).resolve().name or str(other)
        while name in earlier:
            name += "'"
        earlier.append(name)
        theirs, gone = load_class(other, cohort=name)
        codes += theirs
        if gone:
            missing_by_out[str(other)] = gone
    result = compare_codes(codes)
    result.missing, result.cohorts = missing_by_out, earlier
    return result
