"""The graded questions of the kit, as data.

This is the public half of every question: its id, what the student writes (a
function or an answer variable), its points and the grader's time limit.  The
notebooks, the self-checks and the grader all read this table, so a question is
renamed or re-weighted in one place.  The hidden half (hidden cases, seeds,
comparators) lives with the grader and never ships to students.

A question id is ``<topic>.<name>``, e.g. ``bandits.epsilon_greedy``; a topic is
a module of ``solutions`` and a notebook ``notebooks/<NN>_<topic>.ipynb``.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from typing import Literal

__all__ = [
    "NOTEBOOKS",
    "QUESTIONS",
    "TOPICS",
    "Question",
    "UnknownQuestionError",
    "get_question",
    "questions_for",
]

#: topic -> notebook file name, in lecture order
NOTEBOOKS: dict[str, str] = {
    "bandits": "01_bandits.ipynb",
    "model_based": "02_model_based.ipynb",
    "direct_evaluation": "03_direct_evaluation.ipynb",
    "td_learning": "04_td_learning.ipynb",
    "q_learning": "05_q_learning.ipynb",
    "exploration": "06_exploration.ipynb",
}
TOPICS: tuple[str, ...] = tuple(NOTEBOOKS)


@dataclass(frozen=True)
class Question:
    """One graded item.

    Attributes:
        id: ``<topic>.<name>``.
        kind: ``"function"`` (the student implements ``name``) or ``"answer"`` (the
            student assigns a number to the variable ``name`` in an answer cell).
        points: what the question is worth.
        time_limit: wall-clock seconds the grader allows for all of its cases.
        summary: one line saying what is asked.
    """

    id: str
    kind: Literal["function", "answer"]
    points: float
    time_limit: float
    summary: str

    @property
    def topic(self) -> str:
        return self.id.split(".", 1)[0]

    @property
    def name(self) -> str:
        return self.id.split(".", 1)[1]


def _f(id: str, points: float, summary: str, time_limit: float = 10.0) -> Question:
    return Question(id, "function", points, time_limit, summary)


def _a(id: str, points: float, summary: str) -> Question:
    return Question(id, "answer", points, 2.0, summary)


QUESTIONS: tuple[Question, ...] = (
    # 01 bandits
    _f("bandits.greedy_probability", 1, "probability that epsilon-greedy picks the greedy action"),
    _f("bandits.epsilon_greedy", 2, "epsilon-greedy action choice with random tie-breaking"),
    _f("bandits.update_sample_average", 1, "incremental sample-average update"),
    _f("bandits.run_testbed", 3, "the 10-armed testbed (Figure 2.2)", time_limit=60.0),
    _a("bandits.ANSWER_EXERCISE_2_1", 1, "Exercise 2.1: P(greedy action), k = 2, epsilon = 0.5"),
    # 02 model_based
    _f("model_based.transition_probs", 1, "p(s' | s, a) from p(s', r | s, a), eq. 3.4"),
    _f("model_based.expected_reward", 1, "r(s, a), eq. 3.5"),
    _f("model_based.expected_reward_next", 1, "r(s, a, s'), eq. 3.6"),
    _f("model_based.estimate_model", 2, "T_hat and R_hat from recorded episodes"),
    _f("model_based.expected_value_model_based", 1, "E[A] from the learned distribution"),
    _f("model_based.expected_value_model_free", 1, "E[A] as the sample mean"),
    _f("model_based.evaluate_learned_model", 2, "policy values in the learned MDP"),
    _a("model_based.ANSWER_P_HAT_D_GIVEN_C_EAST", 1, "p_hat(D | C, east) from the four episodes"),
    _a("model_based.ANSWER_R_HAT_C_EAST_D", 1, "r_hat(C, east, D) from the four episodes"),
    # 03 direct_evaluation
    _f("direct_evaluation.discounted_returns", 1, "G_t for every step, computed backwards"),
    _f("direct_evaluation.mc_evaluate", 3, "direct (Monte Carlo) evaluation of V"),
    _f("direct_evaluation.mc_evaluate_q", 2, "direct evaluation of Q"),
    _a("direct_evaluation.ANSWER_V_C", 1, "V(C) after the four A-E episodes"),
    _a("direct_evaluation.ANSWER_V_3_2", 1, "v(3, 2) after the three 4x3 trials"),
    # 04 td_learning
    _f("td_learning.td0_update", 2, "one TD(0) update"),
    _f("td_learning.td0_evaluate", 1, "TD(0) replayed over recorded episodes"),
    _f("td_learning.td0_online", 2, "TD(0) while following a policy in an environment", 30.0),
    _f("td_learning.ema", 1, "the exponential moving average"),
    _f("td_learning.ema_weights", 1, "the weights of the samples and of x0 in the EMA"),
    _a("td_learning.ANSWER_TD_V_B", 1, "V(B) after (B, east, C), -2"),
    _a("td_learning.ANSWER_TD_V_C", 1, "V(C) after (C, east, D), -2"),
    _a("td_learning.ANSWER_EMA_X0_WEIGHT", 1, "weight of x0 in the EMA after n = 10, alpha = 0.1"),
    # 05 q_learning
    _f("q_learning.q_value_iteration", 2, "Q-value iteration on a known model"),
    _f("q_learning.greedy_policy", 1, "the greedy policy of a Q table"),
    _f("q_learning.q_learning_update", 2, "one Q-learning update"),
    _f("q_learning.sarsa_update", 1, "one SARSA update"),
    _f("q_learning.q_learning", 3, "tabular Q-learning with epsilon-greedy behaviour", 60.0),
    _f("q_learning.sarsa", 2, "tabular SARSA with epsilon-greedy behaviour", 60.0),
    # 06 exploration
    _f("exploration.exploration_function", 1, "the optimistic value u + k / (n + 1)"),
    _f("exploration.explore_action", 1, "argmax of the exploration function"),
    _f("exploration.epsilon_schedule", 1, "linearly decaying epsilon"),
    _f("exploration.ucb_action", 2, "upper-confidence-bound action selection"),
    _f(
        "exploration.q_learning_exploration",
        3,
        "Q-learning driven by the exploration function",
        60.0,
    ),
)

_BY_ID = {q.id: q for q in QUESTIONS}


class UnknownQuestionError(KeyError):
    """A question id that is not in :data:`QUESTIONS`; the message suggests close ids."""

    def __init__(self, qid: str):
        close = difflib.get_close_matches(qid, list(_BY_ID), n=3, cutoff=0.5)
        hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        super().__init__(f"unknown question {qid!r}.{hint}")
        self.qid = qid
        self.suggestions = close

    def __str__(self) -> str:  # KeyError quotes its argument; we want the sentence
        return str(self.args[0])


def get_question(qid: str) -> Question:
    """The question with id ``qid``; raises :class:`UnknownQuestionError` with suggestions."""
    try:
        return _BY_ID[qid]
    except KeyError:
        raise UnknownQuestionError(qid) from None


def questions_for(topic: str) -> tuple[Question, ...]:
    """The questions of one topic, in notebook order."""
    if topic not in NOTEBOOKS:
        close = difflib.get_close_matches(topic, TOPICS, n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise ValueError(f"unknown topic {topic!r}.{hint}")
    return tuple(q for q in QUESTIONS if q.topic == topic)
