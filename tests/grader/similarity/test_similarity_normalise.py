"""The normalised tokens: what a disguise changes does not count, what code does does.

Each disguise comes with its control: a change of what the code computes (another
library call, another operator, statements that depend on each other swapped) still
shows in the tokens.
"""

from __future__ import annotations

import pytest

from grader.similarity.fingerprint import winnow
from grader.similarity.normalise import tokens

BASE = """
import numpy as np

def f(Q, eps, rng):
    if rng.random() < eps:
        return int(rng.integers(len(Q)))
    best = np.flatnonzero(Q == Q.max())
    total = 0.0
    count = 0
    return int(rng.choice(best))
"""

SAME = {
    "renamed, numbers and module alias changed": """
import numpy as numpy_module

def f(values, e, g):
    if g.random() < e:
        return int(g.integers(len(values)))
    winners = numpy_module.flatnonzero(values == values.max())
    acc = 1.5
    n = 7
    return int(g.choice(winners))
""",
    "comments, docstring, layout, type hints": '''
import numpy as np

def f(Q: np.ndarray, eps: float, rng) -> int:
    """Docstring."""
    if (rng.random() < eps):  # explore
        return int(rng.integers(
            len(Q)))
    best = np.flatnonzero(Q == Q.max()); total = 0.0
    count = 0
    return int(rng.choice(best))
''',
    "independent statements reordered": """
import numpy as np

def f(Q, eps, rng):
    if rng.random() < eps:
        return int(rng.integers(len(Q)))
    count = 0
    total = 0.0
    best = np.flatnonzero(Q == Q.max())
    return int(rng.choice(best))
""",
    "dead code added": """
import numpy as np

def f(Q, eps, rng):
    spare = np.zeros(3)
    if rng.random() < eps:
        return int(rng.integers(len(Q)))
        print("never")
    if False:
        Q = Q * 2
    best = np.flatnonzero(Q == Q.max())
    unused = best * 2

    def never_called():
        return 1

    total = 0.0
    count = 0
    print(best)
    return int(rng.choice(best))
    pass
""",
    "part moved into a helper": """
import numpy as np

def _ties(values):
    return np.flatnonzero(values == values.max())

def f(Q, eps, rng):
    if rng.random() < eps:
        return int(rng.integers(len(Q)))
    best = _ties(Q)
    total = 0.0
    count = 0
    return int(rng.choice(best))
""",
}

DIFFERENT = {
    "another library call": BASE.replace("np.flatnonzero", "np.argwhere"),
    "another operator": BASE.replace("rng.random() < eps", "rng.random() > eps"),
    "another method": BASE.replace("rng.choice(best)", "rng.permutation(best)"),
    "dependent statements swapped": """
import numpy as np

def f(Q, eps, rng):
    best = np.flatnonzero(Q == Q.max())
    if rng.random() < eps:
        return int(rng.integers(len(Q)))
    total = 0.0
    count = 0
    return int(rng.choice(best))
""",
}


def _texts(source: str) -> list[str]:
    return [t.text for t in tokens(source, "f")]


@pytest.mark.parametrize("disguise", sorted(SAME))
def test_a_disguise_leaves_the_tokens_as_they_were(disguise):
    assert _texts(SAME[disguise]) == _texts(BASE)


@pytest.mark.parametrize("change", sorted(DIFFERENT))
def test_a_change_of_what_the_code_does_shows(change):
    assert _texts(DIFFERENT[change]) != _texts(BASE)


def test_names_the_student_did_not_choose_are_kept():
    texts = _texts(BASE)
    assert {"numpy.flatnonzero", ".integers", ".choice", "len", "int"} <= set(texts)
    assert not {"Q", "eps", "rng", "best"} & set(texts)


def test_another_graded_function_is_named_not_inlined():
    source = """
def td0_update(V, s, r, s_next, alpha, gamma):
    V[s] = V.get(s, 0.0) + alpha * (r - V.get(s, 0.0))
    return V

def td0_evaluate(episodes, alpha, gamma, V0=None):
    V = dict(V0 or {})
    for episode in episodes:
        for s, a, r, s_next in episode:
            V = td0_update(V, s, r, s_next, alpha, gamma)
    return V
"""
    texts = [t.text for t in tokens(source, "td0_evaluate", frozenset({"td0_update"}))]
    assert "graded:td0_update" in texts and ".get" not in texts
    inlined = [t.text for t in tokens(source, "td0_evaluate")]  # the control
    assert ".get" in inlined


def test_tokens_know_their_lines_and_unparsable_code_gives_none():
    toks = tokens(BASE, "f")
    assert {t.line for t in toks if t.text == "numpy.flatnonzero"} == {7}
    assert tokens("def f(:\n", "f") == [] and tokens(BASE, "g") == []


def test_winnowing_finds_a_shared_run_wherever_it_is():
    toks = tokens(BASE, "f")
    moved = tokens(SAME["part moved into a helper"], "f")
    a, b = winnow(toks), winnow(moved)
    assert a.hashes == b.hashes and len(a.hashes) >= 3
    # only the template's k-grams are removed: pass them all, nothing is left
    from grader.similarity.fingerprint import kgram_hashes

    assert not winnow(toks, frozenset(kgram_hashes(toks))).where


def test_a_helper_s_statements_take_their_place_in_the_canonical_order():
    inline = """
import numpy as np

def g(Q):
    w = np.abs(Q)
    b = np.sort(w)
    c = len(Q)
    return b, c
"""
    helper = """
import numpy as np

def _sorted_abs(v):
    w = np.abs(v)
    return np.sort(w)

def g(Q):
    c = len(Q)
    b = _sorted_abs(Q)
    return b, c
"""
    assert [t.text for t in tokens(helper, "g")] == [t.text for t in tokens(inline, "g")]
    swapped = inline.replace("np.abs(Q)", "np.abs(c)")  # the control: now w needs c
    assert [t.text for t in tokens(swapped, "g")] != [t.text for t in tokens(inline, "g")]
