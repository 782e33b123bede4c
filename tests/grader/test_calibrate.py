"""calibrate measures the statistical checks only: a reproducibility gate, judged from
the moved-seed runs the grader's workers add, is not measured (judged bare, without
them, the reference failed every gate in every variant)."""

from __future__ import annotations

from grader.commands.calibrate import judge_variant
from grader.engine.judge.specs import get_spec


def test_the_reference_passes_every_measured_case_and_no_gate_is_measured():
    qid = "bandits.epsilon_greedy"
    gates = {c.hidden_label or c.label for c in get_spec(qid).cases(2) if c.gate}
    assert gates  # the question has a gate: what is left out is real
    rows = judge_variant(qid, 2)
    labels = {label for label, *_ in rows}
    assert rows and not labels & gates
    assert all(score == 1.0 for _label, score, _parts, _margin in rows), rows
