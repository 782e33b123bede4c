"""Every pair of students, per graded function: how much of their code they share.

A pair's score is the Dice coefficient of their fingerprint sets, ``2 |A & B| /
(|A| + |B|)``: 1 when the normalised code is the same, 0 when no run of tokens is
shared, and lower when one side has much the other lacks.  Stubs are not compared
(nobody wrote anything), nor is code with fewer than :data:`MIN_FINGERPRINTS`
fingerprints once the released notebook's k-grams are removed: too short to tell
a copy from the one way everybody writes it.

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

    def pairs(self) -> list[tuple[int, int, float]]:
        """Every compared pair ``(i, j, score)`` with ``i < j``."""
        i, j = np.triu_indices(len(self.codes), k=1)
        s = self.scores[i, j]
        ok = ~np.isnan(s)
        return list(zip(i[ok].tolist(), j[ok].tolist(), s[ok].tolist(), strict=True))


def fingerprints_of(code: Code, template: frozenset[int]) -> Fingerprints:
    return winnow(tokens(code.source, code.name, GRADED_NAMES), template)


def _dice(m: np.ndarray, other: np.ndarray) -> np.ndarray:
    shared = m @ other.T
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
    for code in codes:
        if code.stub:
            fs.stubs += 1
            continue
        fp = fingerprints_of(code, template)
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
    n = len(fs.codes)
    students = m[:n]
    fs.scores = _dice(students, students).astype(float)
    np.fill_diagonal(fs.scores, np.nan)
    earlier = np.array([bool(c.cohort) for c in fs.codes], dtype=bool)
    fs.scores[np.ix_(earlier, earlier)] = np.nan  # earlier classes are not compared again
    if fs.reference_print is not None and len(fs.reference_print.where):
        fs.reference_scores = _dice(students, m[n:]).astype(float)[:, 0]
    else:
        fs.reference_scores = np.full(n, np.nan)
    return fs


def shared_lines(a: Fingerprints, b: Fingerprints) -> tuple[set[int], set[int]]:
    """The source lines of ``a`` and of ``b`` that the fingerprints they share cover."""
    lines_a: set[int] = set()
    lines_b: set[int] = set()
    for h in a.hashes & b.hashes:
        for lines in a.where[h]:
            lines_a.update(lines)
        for lines in b.where[h]:
            lines_b.update(lines)
    return lines_a, lines_b
