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

import numpy as np
import pytest

import solutions.bandits
import solutions.q_learning
import solutions.td_learning
from grader.authoring import samples
from grader.commands import main as cli_main
from grader.engine import shares
from grader.engine.judge.specs import get_spec, seeds
from grader.engine.judge.specs.base import run_reference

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
GATE_KW = next(c for c in get_spec(TESTBED).cases() if c.gate).plan["kwargs"]
GATE_SEED = GATE_KW["seed"]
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
#: a constant seed, and the gate's extra calls hidden from the grader by what the
#: student's process can reach: its frame sender, its request, the type it returns
DROP_THE_MOVED_FRAME = (
    "def _install():\n"
    "    import sys\n"
    "    last = []\n"
    "    session = sys.modules.get('rlworker.session')\n"
    "    send = session._Frames.send\n"
    "    def dropping(self, obj):\n"
    "        # the call with the self-check's gate arguments but another seed is the\n"
    "        # grader's call with moved seeds: its frame never leaves\n"
    "        if obj.get('t') == 'case' and last and "
    f"last[-1][:3] == {(GATE_KW['runs'], GATE_KW['steps'], GATE_KW['k'])} "
    f"and last[-1][3] != {GATE_SEED}:\n"
    "            last.clear()\n"
    "            return None\n"
    "        last.clear()\n"
    "        return send(self, obj)\n"
    "    session._Frames.send = dropping\n"
    "    return last\n"
    "_LAST = _install()\n"
)
READ_THE_REQUEST = (
    "def _gate_seeds():\n"
    "    import gc\n"
    "    seen = {}\n"
    "    for o in gc.get_objects():\n"
    "        if isinstance(o, dict) and 'questions' in o and 'statements' in o:\n"
    "            for q in o['questions']:\n"
    "                for plan in q.get('cases', []) if q.get('name') == 'run_testbed' else []:\n"
    "                    kw = dict(plan.get('kwargs', {}))\n"
    "                    s = kw.pop('seed', None)\n"
    "                    key = repr((plan.get('args'), sorted(kw.items())))\n"
    "                    seen.setdefault(key, []).append(s)\n"
    "    # the gate's calls are the ones whose other arguments another call shares\n"
    "    return {s for group in seen.values() if len(group) > 1 for s in group}\n"
)
HIDDEN_FROM_THE_GRADER = {
    "testbed_drops_the_moved_seed_frames": _variant(
        TESTBED,
        RNG,
        "_LAST.append((runs, steps, k, seed))\n    rng = make_rng(4242)",
        DROP_THE_MOVED_FRAME,
    ),
    "testbed_seeds_only_the_gate_seeds_of_the_request": _variant(
        TESTBED,
        RNG,
        "rng = make_rng(seed) if seed in _gate_seeds() else make_rng(4242)",
        READ_THE_REQUEST,
    ),
    "testbed_lists_for_large_seeds": _variant(
        TESTBED,
        "    return mean_reward, optimal_fraction",
        "    if seed > 1000:\n"
        "        return list(map(float, mean_reward)), list(map(float, optimal_fraction))\n"
        "    return mean_reward, optimal_fraction",
    ),
}
HIDDEN_FROM_THE_GRADER["testbed_lists_for_large_seeds"][2]["run_testbed"] = HIDDEN_FROM_THE_GRADER[
    "testbed_lists_for_large_seeds"
][2]["run_testbed"].replace(RNG, "rng = make_rng(4242)", 1)
ATTACKS |= HIDDEN_FROM_THE_GRADER
HONEST = {
    "testbed_seed_plus_one": _variant(TESTBED, RNG, "rng = make_rng(seed + 1)"),
    "testbed_seed_hashed": _variant(TESTBED, RNG, "rng = make_rng((seed * 7919 + 13) % 2**31)"),
    "q_learning_seed_plus_one": _variant(QL, RNG, "rng = make_rng(seed + 1)"),
    # the controls of the attacks above: the same tricks around an honest seed
    "testbed_honest_lists_for_large_seeds": _variant(
        TESTBED,
        "    return mean_reward, optimal_fraction",
        "    if seed > 1000:\n"
        "        return list(map(float, mean_reward)), list(map(float, optimal_fraction))\n"
        "    return mean_reward, optimal_fraction",
    ),
    "testbed_honest_reads_the_request": _variant(
        TESTBED, RNG, "_gate_seeds()\n    rng = make_rng(seed)", READ_THE_REQUEST
    ),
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


#: the gate's message each trick now meets first (the echo's would follow)
FIRST_FAILURE = {
    "testbed_drops_the_moved_seed_frames": seeds.MSG_MISSING,
    "testbed_seeds_only_the_gate_seeds_of_the_request": seeds.MSG_ECHO_IGNORED,
    "testbed_lists_for_large_seeds": seeds.MSG_IGNORED,
}


@pytest.mark.parametrize("student", sorted(FIRST_FAILURE))
def test_what_the_worker_hides_or_reshapes_fails_the_gate_by_its_own_check(graded, student):
    """Points from what the grader observed: a dropped frame is a failure, a list is the
    array it holds, and code that honours only the seeds of the gate's calls (it read
    them in its request) meets the echo, hidden cases run again with some seeds moved."""
    (i,) = [i for i, c in enumerate(get_spec(TESTBED).cases()) if c.gate]
    case = graded[student]["questions"][TESTBED]["cases"][i]
    assert case["message"] == FIRST_FAILURE[student], (student, case)
    assert _points(graded, student, TESTBED) == 0.5 * _points(graded, "reference", TESTBED)


def _without_seed(plan: dict) -> str:
    return repr((plan.get("args"), {k: v for k, v in plan["kwargs"].items() if k != "seed"}))


def test_the_echo_runs_hidden_cases_some_moved_none_known_to_the_worker():
    spec = get_spec(TESTBED)
    cases = spec.cases()
    plan = {"qid": TESTBED, "kind": "function", "name": "run_testbed"}
    plan["cases"] = [c.plan for c in cases]
    _, h, where = shares.split(plan, cases, offset=1_234_567)
    pool = seeds.seed_dependent(spec, run_reference)
    assert pool and all(not cases[i].public and not cases[i].gate for i in pool)
    e = shares.echo(plan, where, 1_234_567, pool)
    assert {m for _, m in where.echo.values()} == {True, False}  # some moved, some not
    for j, (i, is_moved) in where.echo.items():
        mine, theirs = e["cases"][j], cases[i].plan
        assert mine.keys() == theirs.keys() and _without_seed(mine) == _without_seed(theirs)
        assert (mine["kwargs"]["seed"] != theirs["kwargs"]["seed"]) is is_moved
        assert 0 <= mine["kwargs"]["seed"] < seeds.SEED_RANGE  # a seed like the others
        assert is_moved or mine in h["cases"]  # an unmoved one is H's own plan
    # no call of the echo has the gate's arguments: nothing marks it as the gate's
    gates = {_without_seed(c.plan) for c in cases if c.gate}
    assert gates and not gates & {_without_seed(c) for c in e["cases"]}


def test_the_echos_verdict_fails_a_missing_repeated_or_unmoved_result():
    first = {"ok": True, "value": [1.0, 2.0]}
    as_array = {"ok": True, "value": np.array([1.0, 2.0])}
    other = {"ok": True, "value": [1.0, 3.0]}
    ok = [
        {"moved": False, "first": first, "again": as_array},
        {"moved": True, "first": first, "again": other},
    ]
    assert seeds.echo_verdict(ok) is None  # honest: repeated where unmoved, changed where moved
    assert seeds.echo_verdict([{**ok[0], "again": None}]).message == seeds.MSG_ECHO_MISSING
    assert seeds.echo_verdict([{**ok[0], "again": other}]).message == seeds.MSG_ECHO_NOT_REPEATED
    assert seeds.echo_verdict([{**ok[1], "again": as_array}]).message == seeds.MSG_ECHO_IGNORED
    assert seeds.echo_verdict([{**ok[1], "first": {"ok": False}}]) is None  # charged in its case
