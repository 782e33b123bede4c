"""The public cases of every graded function, one module per topic.

``CASES[question id]`` is the list of :mod:`~assignments.selfcheck.spec` cases the
self-check runs for that question.  Numeric answers have no cases: only their form
is checked.
"""

from __future__ import annotations

from assignments.selfcheck.cases import (
    bandits,
    direct_evaluation,
    exploration,
    model_based,
    q_learning,
    td_learning,
    testbed,
)

CASES: dict[str, list] = {
    **bandits.CASES,
    **testbed.CASES,
    **model_based.CASES,
    **direct_evaluation.CASES,
    **td_learning.CASES,
    **q_learning.CASES,
    **exploration.CASES,
}

__all__ = ["CASES"]
