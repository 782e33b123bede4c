"""A caller passes for its callee's mistake only when the callee that ran beside it is
the one graded in the callee's own question: a paste into notebook 05 that differs from
notebook 01's ``epsilon_greedy`` is notebook 05's own code, and its mistake is charged
in ``q_learning`` / ``sarsa``; a paste of the same code (other docstring, comments,
layout) is the graded one.  Recognised by content, never by position."""

from __future__ import annotations

import pytest
from conftest import notebook
from fixtures.variants import MISTAKES
from test_callee_tables import SHORT_CAP, _grade, _namespace

from grader.engine.extract import extract
from grader.engine.graded_callees import not_graded_here
from grader.engine.intake import TopicNotebook
from grader.engine.judge.specs import callees

INVERTED = next(m for m in MISTAKES if m.name == "inverted_epsilon").sources["epsilon_greedy"]
#: the same function, written out otherwise: a docstring, a comment, other layout
INVERTED_RESTYLED = '''
def epsilon_greedy(Q, epsilon, rng):
    """My epsilon-greedy, pasted from notebook 01."""
    Q = np.asarray(Q)  # the estimates
    if rng.random() > epsilon:
        return int(rng.integers(Q.size))

    return int(rng.choice(np.flatnonzero(Q == Q.max())))
'''


def _foreign(bandits: str | None, pasted: str | None) -> set[str]:
    ours = notebook("q_learning", {"epsilon_greedy": pasted} if pasted else {}, standalone=False)
    others = {}
    if bandits is not None:
        nb = notebook("bandits", {"epsilon_greedy": bandits} if bandits else {})
        others["bandits"] = TopicNotebook("bandits", "01_bandits.ipynb", nb, None)
    ext = extract(ours, ["q_learning", "sarsa", "q_learning_update", "sarsa_update"])
    return not_graded_here(ext, "q_learning", others)


@pytest.mark.parametrize(
    ("bandits", "pasted", "foreign"),
    [
        ("", INVERTED, {"epsilon_greedy"}),  # 01 correct, 05's paste wrong: 05's code
        (INVERTED, "", {"epsilon_greedy"}),  # 01 wrong, 05's paste correct: 05's code too
        (INVERTED, INVERTED, set()),  # the same paste: the graded one
        (INVERTED, INVERTED_RESTYLED, set()),  # the same code, written out otherwise
        ("", None, set()),  # the reference's paste of the reference's function
        (None, INVERTED, {"epsilon_greedy"}),  # no notebook 01: graded nowhere
    ],
    ids=["paste-wrong", "paste-right-01-wrong", "same", "restyled", "reference", "no-01"],
)
def test_a_paste_is_the_graded_callee_only_when_it_is_the_same_code(bandits, pasted, foreign):
    assert _foreign(bandits, pasted) == foreign


def test_a_wrong_callee_that_is_not_the_graded_one_is_charged_in_the_caller():
    """The same run, judged twice: credited while its epsilon_greedy is the graded one,
    charged when it is not (then no case names the callee)."""
    ns = _namespace(INVERTED)
    credited = _grade("q_learning.sarsa", ns, "GridWorld", SHORT_CAP)
    assert credited.points == credited.max_points, credited.message
    assert "judged with your epsilon_greedy" in credited.message
    with callees.not_graded_here({"epsilon_greedy"}):
        charged = _grade("q_learning.sarsa", ns, "GridWorld", SHORT_CAP)
    assert charged.points < charged.max_points
    assert "judged with your epsilon_greedy" not in charged.message
