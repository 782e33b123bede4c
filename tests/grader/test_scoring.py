"""How case grades become a question's points (grader.engine.judge.score.question_score)."""

from __future__ import annotations

import pytest

from grader.engine.judge.score import GATE_FACTOR, question_score
from grader.engine.results import CaseGrade


def case(score: float, *, public: bool = False, gate: bool = False, weight: float = 1.0):
    return CaseGrade("c", public=public, weight=weight, score=score, message="", gate=gate)


def test_public_cases_earn_nothing_when_hidden_cases_exist():
    # a hard-coded answer to the public cases: they pass, every hidden case fails
    assert question_score([case(1.0, public=True), case(1.0, public=True), case(0.0)]) == 0.0


def test_hidden_cases_are_weighted():
    grades = [case(1.0, public=True), case(1.0, weight=2.0), case(0.0, weight=1.0)]
    assert question_score(grades) == pytest.approx(2 / 3)


def test_a_question_without_hidden_cases_counts_its_public_ones():
    assert question_score([case(1.0, public=True), case(0.0, public=True)]) == 0.5


def test_a_gate_earns_nothing_alone_and_halves_when_failed():
    # a constant function is reproducible: passing the gate alone is worth nothing
    assert question_score([case(1.0, public=True, gate=True), case(0.0)]) == 0.0
    halved = question_score([case(0.0, public=True, gate=True), case(1.0), case(1.0)])
    assert halved == pytest.approx(GATE_FACTOR)
    assert question_score([case(1.0, public=True, gate=True), case(1.0)]) == 1.0


def test_a_case_whose_part_was_credited_to_its_callee_says_so():
    """Every part passed, one only because its fault is a wrong callee's: the case's
    message and reason are the credit's, not a plain "correct" (control: the same parts
    without the credit read "correct")."""
    from grader.engine.judge import check
    from grader.engine.judge.specs.callees import LINKS, REASON_CALLEE, credited

    link = next(link for link in LINKS if link.caller == "q_learning.sarsa")
    parts = [(3.0, check.ok(message="matches the update")), (1.0, check.ok())]
    for v, label in zip(parts, ("update rule", "behaviour"), strict=True):
        v[1].label = label
    plain = check.combine(parts)
    assert plain.passed and plain.message == check.MSG_OK and plain.reason == check.REASON_OK
    behaviour = credited(link)
    behaviour.label = "behaviour"
    got = check.combine([parts[0], (1.0, behaviour)])
    assert got.passed
    assert got.reason == REASON_CALLEE.format(callee=link.name)
    assert got.message == behaviour.message
