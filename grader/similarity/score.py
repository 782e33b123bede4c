"""Every pair of students, per graded function: how much of their code they share.

A pair's score is the Dice coefficient of their fingerprint sets, ``2 |A & B| /
(|A| + |B|)``: 1 when the normalised code is the same, 0 when no run of tokens is
shared, and lower when one side has much the other lacks.  Stubs are not compared
(nobody wrote anything), nor is code with fewer than :data:`MIN_FINGERPRINTS`
fingerprints once the released notebook's k-grams are removed: too short to tell
a copy from the way everybody writes it.  A fingerprint that many students have
(more than :data:`COMMON_MIN` and :data:`COMMON_SHARE` of the class) is the usual
way to write the function: as in MOSS, sharing it is no evidence, so it counts in
no pair's ``A & B`` (it still counts in ``|A|``, so common code dilutes nothing).

All pairs of a function are counted at once, as a product of 0/1 matrices (students
by fingerprints), so a class of 200 costs milliseconds per function.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from grader.similarity.corpus import GRADED_NAMES, Code
from grader.similarity.fingerprint import Fingerprints, winnow
from grader.similarity.normalise import tokens

MIN_FINGERPRINTS = 5
#: a fingerprint more than this many students have, and more than this share of the
#: class, is ignored (MOSS's ``-m``, Dolos's threshold): it is how the function is
#: usually written
COMMON_MIN = 10
COMMON_SHARE = 0.2


@dataclass
class FunctionScores:
    """One graded function across the class (and any earlier classes)."""

    qid: str
    codes: list[Code] = field(default_factory=list)  #: those compared
    prints: list[Fingerprints] = field(default_factory=list)
    #: ``scores[i, j]``: the pair's score; NaN where a pair is not compared (the
    #: diagonal, two students of earlier classes)
    scores: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    reference: Code | None = None
    reference_print: Fingerprints | None = None
    #: ``reference_scores[i]``: codes[i] against the reference (NaN without one)
    reference_scores: np.ndarray = field(default_factory=lambda: np.zeros(0))
    short: list[Code] = field(default_factory=list)  #: attempted, too short to compare
    stubs: int = 0
    common: frozenset[int] = frozenset()  #: fingerprints too common to count
    #: code the comparison failed on (ours, never the student's): (code, why)
    failed: list[tuple[Code, str]] = field(default_factory=list)

    def pairs(self) -> list[tuple[int, int, float]]:
        """Every compared pair ``(i, j, score)`` with ``i < j``."""
        i, j = np.triu_indices(len(self.codes), k=1)
        s = self.scores[i, j]
        ok = ~np.isnan(s)
        return list(zip(i[ok].tolist(), j[ok].tolist(), s[ok].tolist(), strict=True))


def fingerprints_of(code: Code, template: frozenset[int]) -> Fingerprints:
    return winnow(tokens(code.source, code.name, GRADED_NAMES), template)


def common_hashes(prints: list[Fingerprints]) -> frozenset[int]:
    """The fingerprints more than :data:`COMMON_MIN` students and :data:`COMMON_SHARE` of
    the class have: how the function is usually written, evidence against nobody."""
    limit = max(COMMON_MIN, COMMON_SHARE * len(prints))
    counts: dict[int, int] = {}
    for fp in prints:
        for h in fp.where:
            counts[h] = counts.get(h, 0) + 1
    return frozenset(h for h, n in counts.items() if n > limit)


def _dice(m: np.ndarray, other: np.ndarray, rare: np.ndarray) -> np.ndarray:
    """``2 |A & B| / (|A| + |B|)`` for every row pair, counting in ``A & B`` only the
    ``rare`` columns: common code neither raises a score nor dilutes it."""
    shared = (m * rare) @ other.T
    sizes_a = m.sum(axis=1)[:, None]
    sizes_b = other.sum(axis=1)[None, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        return 2.0 * shared / (sizes_a + sizes_b)


def score_function(
    qid: str, codes: list[Code], reference: Code | None, template: frozenset[int]
) -> FunctionScores:
    """The scores of every pair of ``codes`` (one function's), and of each against
    ``reference``; k-grams in ``template`` count for nobody."""
    fs = FunctionScores(qid, reference=reference)
    seen: dict[tuple[str, str], Fingerprints] = {}  # the same text is fingerprinted once
    attempted: list[tuple[Code, Fingerprints]] = []
    for code in codes:
        if code.stub:
            fs.stubs += 1
            continue
        key = (code.name, code.source)
        fp = seen.get(key)
        if fp is None:
            try:
                fp = seen[key] = fingerprints_of(code, template)
            except Exception as exc:  # noqa: BLE001 -- ours: this code only, never the report
                fs.failed.append((code, f"{type(exc).__name__}: {str(exc)[:200]}"))
                continue
        attempted.append((code, fp))
    fs.common = common_hashes([fp for c, fp in attempted if not c.cohort])
    for code, fp in attempted:
        if len(fp.where) < MIN_FINGERPRINTS:
            fs.short.append(code)
            continue
        fs.codes.append(code)
        fs.prints.append(fp)
    if reference is not None:
        fs.reference_print = fingerprints_of(reference, template)
    columns: dict[int, int] = {}
    everyone = fs.prints + ([fs.reference_print] if fs.reference_print else [])
    for fp in everyone:
        for h in fp.where:
            columns.setdefault(h, len(columns))
    m = np.zeros((len(everyone), max(len(columns), 1)), dtype=np.float32)
    for row, fp in enumerate(everyone):
        m[row, [columns[h] for h in fp.where]] = 1.0
    rare = np.ones(m.shape[1], dtype=np.float32)
    rare[[columns[h] for h in fs.common if h in columns]] = 0.0
    n = len(fs.codes)
    students = m[:n]
    fs.scores = _dice(students, students, rare).astype(float)
    np.fill_diagonal(fs.scores, np.nan)
    earlier = np.array([bool(c.cohort) for c in fs.codes], dtype=bool)
    fs.scores[np.ix_(earlier, earlier)] = np.nan  # earlier classes are not compared again
    if fs.reference_print is not None and len(fs.reference_print.where):
        fs.reference_scores = _dice(students, m[n:], rare).astype(float)[:, 0]
    else:
        fs.reference_scores = np.full(n, np.nan)
    return fs


def shared_lines(
    a: Fingerprints, b: Fingerprints, common: frozenset[int] = frozenset()
) -> tuple[set[int], set[int]]:
    """The source lines of ``a`` and of ``b`` that the fingerprints they share (and
    that are not ``common``) cover."""
    lines_a: set[int] = set()
    lines_b: set[int] = set()
    for h in (a.hashes & b.hashes) - common:
        for lines in a.where[h]:
            lines_a.update(lines)
        for lines in b.where[h]:
            lines_b.update(lines)
    return lines_a, lines_b
