"""The lecture's recorded episodes, as plain data.

A recorded episode is a list of steps ``(s, a, r, s_next)``.  The last step of
every episode is the ``exit`` action, which pays the exit reward and leads to the
terminal state ``"x"`` (whose value is 0 by convention: a missing key in ``V``
means 0.0).

``CROSS_EPISODES``
    The four training episodes of the A-E example (CS188's "Cross" world):
    ``A`` above ``C``, ``B`` left of it, ``D`` right, ``E`` below; ``A`` and ``D``
    are exits worth -10 and +10 and every move costs -1.  The policy is
    ``CROSS_POLICY``: B and C go east, E goes north.

``GRID_TRIALS``
    The three trials in Russell & Norvig's 4x3 world (cells ``(col, row)``,
    1-based, ``(1, 1)`` bottom-left), every move costing -0.04, exits ``(4, 3)``
    worth +1 and ``(4, 2)`` worth -1.  Actions follow ``GRID_POLICY``; where a
    trial moves elsewhere than the action points, the move slipped (probability
    0.1 to each side).  The book's third trial steps from (2, 1) to (3, 1), which
    its drawn policy (west at (2, 1)) cannot produce, so ``GRID_POLICY`` has east
    there; the values of the trials do not depend on the action labels.
"""

from __future__ import annotations

TERMINAL = "x"

CROSS_POLICY: dict[str, str] = {"B": "east", "C": "east", "E": "north", "A": "exit", "D": "exit"}

CROSS_EPISODES: list[list[tuple]] = [
    [("B", "east", -1, "C"), ("C", "east", -1, "D"), ("D", "exit", 10, TERMINAL)],
    [("B", "east", -1, "C"), ("C", "east", -1, "D"), ("D", "exit", 10, TERMINAL)],
    [("E", "north", -1, "C"), ("C", "east", -1, "D"), ("D", "exit", 10, TERMINAL)],
    [("E", "north", -1, "C"), ("C", "east", -1, "A"), ("A", "exit", -10, TERMINAL)],
]

GRID_POLICY: dict[tuple[int, int], str] = {
    (1, 1): "north",
    (1, 2): "north",
    (1, 3): "east",
    (2, 3): "east",
    (3, 3): "east",
    (2, 1): "east",
    (3, 1): "west",
    (3, 2): "north",
    (4, 1): "west",
    (4, 3): "exit",
    (4, 2): "exit",
}

STEP_COST = -0.04


def _trial(cells: list[tuple[int, int]], exit_reward: float) -> list[tuple]:
    """Steps of a trial that visits ``cells`` in order and then exits."""
    steps = [
        (s, GRID_POLICY[s], STEP_COST, s_next) for s, s_next in zip(cells, cells[1:], strict=False)
    ]
    steps.append((cells[-1], "exit", exit_reward, TERMINAL))
    return steps


GRID_TRIALS: list[list[tuple]] = [
    _trial([(1, 1), (1, 2), (1, 3), (1, 2), (1, 3), (2, 3), (3, 3), (4, 3)], 1.0),
    _trial([(1, 1), (1, 2), (1, 3), (2, 3), (3, 3), (3, 2), (3, 3), (4, 3)], 1.0),
    _trial([(1, 1), (2, 1), (3, 1), (3, 2), (4, 2)], -1.0),
]

#: The TD example of the lecture: gamma = 1, alpha = 0.5, every value 0 except V(D) = 8,
#: then the two observed transitions (B, east, C) with -2 and (C, east, D) with -2.
TD_EXAMPLE_V0: dict[str, float] = {"A": 0.0, "B": 0.0, "C": 0.0, "D": 8.0, "E": 0.0}
TD_EXAMPLE_STEPS: list[tuple] = [("B", "east", -2, "C"), ("C", "east", -2, "D")]
