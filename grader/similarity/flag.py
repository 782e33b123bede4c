"""Which scores are worth a teacher's look: above the function's own distribution.

A short correct function is written alike by many students, a long one hardly
ever, so no single percentage fits every function.  Each function's threshold comes
from its own pairs: the median and the median absolute deviation (MAD) of all its
pair scores, robust to the few copies among them (Iglewicz and Hoaglin's modified
z-score), and a pair is flagged when

    score >= max(PAIR_FLOOR, median + Z * max(1.4826 * MAD, MIN_SPREAD))

(``1.4826 * MAD`` estimates the standard deviation of a normal spread; the floor
keeps a pair sharing less than most of its code from ever being flagged, and the
least spread keeps a function everybody writes alike from flagging everybody).
The same rule, over every student's score against the hidden reference, with
:data:`REFERENCE_FLOOR`, lists those whose code matches the reference.  In a class of
fewer than :data:`MIN_CLASS` students there is no distribution to speak of: the
floors alone decide, and the report says so.

Clusters are the connected groups of flagged pairs with three or more members:
students sharing one version.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from grader.similarity.score import FunctionScores

Z = 3.5  #: Iglewicz and Hoaglin's cut for a modified z-score
PAIR_FLOOR = 0.6
REFERENCE_FLOOR = 0.7
MIN_SPREAD = 0.05
MIN_CLASS = 8
MIN_CLUSTER = 3
NOTE_SMALL = (
    "fewer than {n} students compared: no distribution, flagged at the floor "
    "({floor:.0%} shared) only"
)


@dataclass(frozen=True)
class Threshold:
    value: float
    median: float | None = None
    mad: float | None = None
    note: str = ""


@dataclass
class FunctionFlags:
    """One function's flagged pairs, clusters and matches of the reference."""

    scores: FunctionScores
    pair_threshold: Threshold
    reference_threshold: Threshold
    pairs: list[tuple[int, int, float]] = field(default_factory=list)  #: highest first
    clusters: list[list[int]] = field(default_factory=list)
    reference: list[tuple[int, float]] = field(default_factory=list)  #: highest first

    @property
    def qid(self) -> str:
        return self.scores.qid


def threshold(values: np.ndarray, floor: float, people: int) -> Threshold:
    """The flagging threshold of one function's scores (see the module's docstring)."""
    values = values[~np.isnan(values)]
    if people < MIN_CLASS or values.size == 0:
        return Threshold(floor, note=NOTE_SMALL.format(n=MIN_CLASS, floor=floor))
    median = float(np.median(values))
    mad = float(np.median(np.abs(values - median)))
    return Threshold(max(floor, median + Z * max(1.4826 * mad, MIN_SPREAD)), median, mad)


def _clusters(n: int, pairs: list[tuple[int, int, float]]) -> list[list[int]]:
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i, j, _ in pairs:
        parent[find(i)] = find(j)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(find(i), []).append(i)
    found = [sorted(g) for g in groups.values() if len(g) >= MIN_CLUSTER]
    return sorted(found, key=lambda g: (-len(g), g))


def flag_function(fs: FunctionScores) -> FunctionFlags:
    """The flags of one function's scores."""
    people = sum(1 for c in fs.codes if not c.cohort)
    everyone = fs.pairs()
    pair_t = threshold(np.array([s for _, _, s in everyone]), PAIR_FLOOR, people)
    ref = fs.reference_scores
    ref_t = threshold(ref, REFERENCE_FLOOR, people)
    ff = FunctionFlags(fs, pair_t, ref_t)
    ff.pairs = sorted(
        ((i, j, s) for i, j, s in everyone if s >= pair_t.value),
        key=lambda p: (-p[2], fs.codes[p[0]].owner, fs.codes[p[1]].owner),
    )
    ff.clusters = _clusters(len(fs.codes), ff.pairs)
    ff.reference = sorted(
        (
            (i, float(s))
            for i, s in enumerate(ref.tolist())
            if not np.isnan(s) and s >= ref_t.value and not fs.codes[i].cohort
        ),
        key=lambda p: (-p[1], fs.codes[p[0]].owner),
    )
    return ff
