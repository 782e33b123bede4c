"""What is stated is judged: every edge case a docstring states, and the case that judges it.

``STATED[question id]`` maps a phrase of the function's docstring (as the notebook
shows it) to the label of a grader case (a public case's label, or a hidden case's
``hidden_label``) that puts exactly that edge case to the function.  A test
(``tests/grader/test_stated_judged.py``) fails when a docstring sentence that states
an edge case (empty inputs, zero sizes, ties, terminal states, inputs left unchanged,
the reset protocol ...) has no phrase here, when a phrase is no longer in the
docstring, or when its case is gone.

:data:`EDGE_WORDS` are the words that make a sentence an edge case to be covered.
"""

from __future__ import annotations

import re

#: a docstring sentence with one of these states an edge case or a rule
EDGE_WORDS = re.compile(
    r"\bempty\b|<= 0|\b[nk] = 0\b|\bN = 0\b|\bc = 0\b|at least|\bties?\b|share the largest"
    r"|\bterminal\b|\bterminated\b|\btruncated\b|unchanged|[Dd]o not change|never tried"
    r"|\b(or|is) None\b|= 0 the|decay_steps <= 0|t >= decay_steps|reset\(seed=seed\)",
)

STATED: dict[str, dict[str, str]] = {
    "bandits.greedy_probability": {
        "at least 1": "a single arm, k = 1",
    },
    "bandits.epsilon_greedy": {
        "share the largest value": "epsilon = 0 breaks ties uniformly at random",
        "Do not change Q": "Q is left unchanged",
    },
    "bandits.run_testbed": {
        "ties broken at random": "epsilon = 0.1 learns the best arm",
        "tie-breaking from the same rng": "a seed repeats a run, another seed does not",
    },
    "model_based.expected_reward_next": {
        "Where p(s' | s, a) = 0 the": "the two-state robot (some s' impossible)",
    },
    "model_based.estimate_model": {
        "Leave the episodes passed in": "the episodes are left unchanged",
    },
    "model_based.expected_value_model_based": {"at least one": "a single sample"},
    "model_based.expected_value_model_free": {"at least one": "1 sample"},
    "model_based.evaluate_learned_model": {
        'the\nterminal "x") keeps value 0': "a learned corridor model, gamma = 1",
        "Leave T_hat, R_hat and policy unchanged": "the model and the policy are left unchanged",
    },
    "direct_evaluation.discounted_returns": {
        "An empty episode has no returns": "an empty episode",
    },
    "direct_evaluation.mc_evaluate": {
        "Leave the episodes passed in unchanged": "the episodes are left unchanged",
    },
    "direct_evaluation.mc_evaluate_q": {
        "the episodes passed in are left unchanged": "the episodes are left unchanged",
    },
    "td_learning.td0_update": {
        "states never seen, and the terminal state, count as 0": (
            "into the terminal state x (value 0)"
        ),
    },
    "td_learning.td0_evaluate": {
        "an empty dict when V0 is None": "the three 4x3 trials, alpha = 0.5, gamma = 1",
        "initial values (dict) or None": "the three 4x3 trials, alpha = 0.5, gamma = 1",
        "the caller's V0 is\nleft unchanged": "V0 and the episodes are left unchanged",
        "Leave the episodes passed in unchanged": "V0 and the episodes are left unchanged",
    },
    "td_learning.ema": {"may be empty": "no samples"},
    "td_learning.td0_online": {
        "env.reset(seed=seed) before the first episode": (
            "one seed, one result (the noisy 4x3 world)"
        ),
        "terminated or truncated": (
            "a policy that bumps into the wall forever: episodes end by the time limit"
        ),
        "r when the step terminated": "the A-E world without noise (starts in B or E), 8 episodes",
    },
    "q_learning.q_value_iteration": {
        "Terminal states have all-zero rows": "the lecture's 4x3 values, gamma = 1",
    },
    "q_learning.greedy_policy": {"lowest index on ties": "with ties, any maximising action"},
    "q_learning.q_learning_update": {
        "target = r if terminated": "a step that terminates: no future value",
        "terminated: whether the step ended": "a step that terminates: no future value",
    },
    "q_learning.sarsa_update": {
        "target = r if terminated": "a step that terminates: no future value",
        "terminated: whether the step ended": "a step that terminates: no future value",
    },
    "q_learning.q_learning": {
        "env.reset(seed=seed) before the first episode": (
            "Q has one row per state; one seed, one result"
        ),
        "terminated or truncated": "CliffWalking: the greedy policy walks the optimal path "
        "(return -13)",
    },
    "q_learning.sarsa": {
        "env.reset(seed=seed) before the first": "Q has one row per state; one seed, one result",
    },
    "exploration.epsilon_schedule": {
        "t >= decay_steps": "after the decay: constant",
        "whenever decay_steps <= 0": "decay_steps <= 0",
    },
    "exploration.exploration_function": {"0 for never": "an untried action, n = 0"},
    "exploration.explore_action": {"ties go to the lowest index": "all tied: the lowest index"},
    "exploration.ucb_action": {
        "never tried (N = 0)": "untried arms come first, lowest index",
        "ties to the lowest index": "a tie goes to the lowest index",
        "c = 0 is greedy": "c = 0 is greedy",
    },
    "exploration.q_learning_exploration": {
        "env.reset(seed=seed) before the first episode": (
            "the same seed twice (GridWorld4x3, 5 episodes)"
        ),
        "terminated or truncated": "rlcourse/Cross-v0, k = 5.0",
        "r if terminated": "rlcourse/Cross-v0, k = 5.0",
    },
}
