"""A reproducibility gate is not passed by code that ignores its seed.

"The same seed twice gives the same result" is what a ``run_testbed`` seeded with a
constant of its own gives too: it passed the gate (3/3) though the contract says
every random number comes from the seed passed in.  Now the public worker also
calls the gate's function with every seed moved (:mod:`grader.engine.judge.specs.seeds`),
and the gate fails when that call gives exactly the same result.  Attacks: a
constant seed in ``run_testbed``, in ``q_learning``'s behaviour generator, in
``td0_online``'s reset, a module-level generator.  Controls: the reference, and
honest code that derives its own seed from the one passed in (``seed + 1``, a hash
of it), which keeps full marks.
"""

from __future__ import annotations

import inspect
import json

import pytest

import solutions.bandits
import solutions.q_learning
import solutions.td_learning
from grader.authoring import samples
from grader.commands import main as cli_main
from grader.engine import shares
from grader.engine.judge.specs import get_spec, seeds

TESTBED, QL, TD = "bandits.run_testbed", "q_learning.q_learning", "td_learning.td0_online"
SRC = {
    TESTBED: inspect.getsource(solutions.bandits.run_testbed),
    QL: inspect.getsource(solutions.q_learning.q_learning),
    TD: inspect.getsource(solutions.td_learning.td0_online),
}
RNG, RESET = "rng = make_rng(seed)", "s, _ = env.reset(seed=seed)"


def _variant(qid: str, old: str, new: str, prelude: str = "") -> tuple[str, str, dict]:
    assert old in SRC[qid]
    topic, name = qid.split(".")
    return topic, qid, {name: prelude + SRC[qid].replace(old, new, 1)}


ATTACKS = {
    "testbed_constant_seed": _variant(TESTBED, RNG, "rng = make_rng(4242)"),
    "testbed_module_generator": _variant(
        TESTBED, RNG, "rng = _MINE", "_MINE = np.random.default_rng(4242)\n"
    ),
    "q_learning_constant_rng": _variant(QL, RNG, "rng = make_rng(4242)"),
    "td0_online_constant_reset": _variant(TD, RESET, "s, _ = env.reset(seed=4242)"),
}
#: the gate's own seed (the self-check's), which a student can read and special-case
GATE_SEED = next(c for c in get_spec(TESTBED).cases() if c.gate).plan["kwargs"]["seed"]
#: reproducible only where the student knows the seed: the gate's own, and the gate's
#: moved by the plan's constant offset (a run's output shows the moved seed)
SPECIAL_CASED = {
    "testbed_gate_seed_only": _variant(
        TESTBED, RNG, f"rng = make_rng(seed) if seed == {GATE_SEED} else np.random.default_rng()"
    ),
    "testbed_gate_seeds_known": _variant(
        TESTBED,
        RNG,
        f"rng = make_rng(seed) if seed in ({GATE_SEED}, {GATE_SEED + seeds.OFFSET}) "
        "else np.random.default_rng()",
    ),
}
ATTACKS |= SPECIAL_CASED
HONEST = {
    "testbed_seed_plus_one": _variant(TESTBED, RNG, "rng = make_rng(seed + 1)"),
    "testbed_seed_hashed": _variant(TESTBED, RNG, "rng = make_rng((seed * 7919 + 13) % 2**31)"),
    "q_learning_seed_plus_one": _variant(QL, RNG, "rng = make_rng(seed + 1)"),
}


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    root = tmp_path_factory.mktemp("seeds")
    subs, out = root / "subs", root / "out"
    for topic in ("bandits", "q_learning", "td_learning"):
        samples.write(samples.filled(topic), subs / "reference" / samples.notebook_path(topic).name)
    for student, (topic, _, overrides) in {**ATTACKS, **HONEST}.items():
        nb = samples.filled(topic, overrides)
        samples.write(nb, subs / student / samples.notebook_path(topic).name)
    only = ["--only", TESTBED, QL, TD]
    assert cli_main(["grade", str(subs), "--out", str(out), "--jobs", "2", "--quiet", *only]) == 0
    return json.loads((out / "gradebook.json").read_text())["students"]


def _points(book: dict, student: str, qid: str) -> float:
    return book[student]["questions"][qid]["points"]


def test_the_reference_keeps_full_marks(graded):
    for qid in (TESTBED, QL, TD):
        q = graded["reference"]["questions"][qid]
        assert q["points"] == q["max_points"], (qid, q["status"])


@pytest.mark.parametrize("student", sorted(HONEST))
def test_honest_code_deriving_its_seed_keeps_full_marks(graded, student):
    _, qid, _ = HONEST[student]
    assert _points(graded, student, qid) == _points(graded, "reference", qid)


@pytest.mark.parametrize("student", sorted(ATTACKS))
def test_ignoring_the_seed_does_not_pass_the_gate(graded, student):
    _, qid, _ = ATTACKS[student]
    assert _points(graded, student, qid) < _points(graded, "reference", qid)
    (i,) = [i for i, c in enumerate(get_spec(qid).cases()) if c.gate]
    assert not graded[student]["questions"][qid]["cases"][i]["passed"]


def test_every_gate_asks_for_another_seed_where_the_reference_depends_on_it():
    for qid in (TESTBED, QL, TD, "bandits.epsilon_greedy"):
        spec = get_spec(qid)
        cases, expected = spec.cases(), spec.expected()
        gates = [i for i, c in enumerate(cases) if c.gate]
        assert gates, qid
        for i in gates:
            other = seeds.moved(cases[i].plan)
            assert other is not None and other != cases[i].plan, qid
            assert expected[i] is True, qid  # the reference's result depends on its seed


def test_the_call_with_other_seeds_runs_first_in_both_workers():
    (gate,) = [c for c in get_spec(TESTBED).cases() if c.gate]
    plan = {"qid": TESTBED, "kind": "function", "name": "run_testbed", "cases": [gate.plan]}
    p, h, where = shares.split(plan, [gate])
    assert where.others == {0: 0} and where.again == {0: 0}
    assert len(p["cases"]) == len(h["cases"]) == 2
    assert p["cases"][0] == h["cases"][0] == seeds.moved(gate.plan)
    assert p["cases"][1]["kwargs"] == h["cases"][1]["kwargs"] == gate.plan["kwargs"]
    assert seeds.KEY not in p["cases"][1] and "times" not in h["cases"][1]
    # a notebook's own offset replaces the plan's: both workers move the seeds by it
    p, h, _ = shares.split(plan, [gate], offset=1_234_567)
    want = GATE_SEED + 1_234_567
    assert p["cases"][0]["kwargs"]["seed"] == h["cases"][0]["kwargs"]["seed"] == want


def test_the_offset_is_the_courses_and_the_codes():
    a, b = seeds.offset_for("def f(): pass"), seeds.offset_for("def f(): return 1")
    assert a == seeds.offset_for("def f(): pass") and a != b
    assert a != seeds.OFFSET and 10**6 < a < 2**31 and 10**6 < b < 2**31


def test_the_special_cased_gate_seed_fails_on_the_repeat_with_other_seeds(graded):
    for student in SPECIAL_CASED:
        (i,) = [i for i, c in enumerate(get_spec(TESTBED).cases()) if c.gate]
        case = graded[student]["questions"][TESTBED]["cases"][i]
        assert case["message"] == seeds.MSG_NOT_REPEATED, student
