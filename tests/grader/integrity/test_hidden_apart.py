"""The hidden cases run in a worker of their own, and a gate's two calls in two.

Each notebook runs in two workers (:mod:`grader.engine.shares`): ``P`` gets the
public cases and the first call of each reproducibility gate, and only its output
reaches the feedback; ``H`` gets the hidden cases and the gates' second calls, and
sends back values only.  Attacks: a student who finds the grader's plans through
``gc`` (in module code, in a public case, in a hidden case) and prints them, raises
them, returns them or names an exception class after them; a ``run_testbed`` and a
``td0_online`` that ignore their seed and memoise on their arguments (in memory,
or through a file in ``/tmp``, ``/dev/shm``, the working folder or ``$HOME``) so
that the gate's second call repeats the first.  Controls: the reference, an honest
print in a public case (shown), and the same memo run in ONE worker (it passes the
gate there: what stops it is the split).
"""

from __future__ import annotations

import inspect
import json
import re
from pathlib import Path

import pytest

import solutions.bandits
import solutions.td_learning
from grader.authoring import samples
from grader.commands import main as cli_main
from grader.engine.judge.specs import get_spec
from grader.engine.judge.specs.base import Outcome
from grader.engine.sandbox import NAMESPACE, UID

TESTBED = "bandits.run_testbed"
TD = "td_learning.td0_online"
HONEST_MARK = "HONEST-PRINT-4711"

#: finds every plan the worker holds (any dict with "args" or "kwargs") and every
#: large integer in them (the seeds), in a compact list
FIND = (
    "import gc as _gc\n"
    "def _seeds():\n"
    "    out = set()\n"
    "    def walk(x, depth=0):\n"
    "        if depth > 12:\n"
    "            return\n"
    "        if isinstance(x, dict):\n"
    "            for v in list(x.values()):\n"
    "                walk(v, depth + 1)\n"
    "        elif isinstance(x, (list, tuple)):\n"
    "            for v in list(x)[:200]:\n"
    "                walk(v, depth + 1)\n"
    "        elif type(x) is int and x > 99999:\n"
    "            out.add(x)\n"
    "    for o in _gc.get_objects():\n"
    "        if isinstance(o, dict) and ('args' in o or 'kwargs' in o):\n"
    "            walk(o)\n"
    "    return sorted(out)\n"
)
SIG = "def run_testbed(epsilon, *, runs=2000, steps=1000, k=10, seed=0):\n"
LEAKS = {
    # module code runs only when a graded function needs it: run_testbed reads both names
    "leak_module": FIND + "_P = print('MODULE', _seeds())\n"
    "def _module():\n    raise ValueError('LEAK %r' % _seeds())\n"
    "_M = _module()\n" + SIG + "    _ = (_P, _M)\n    return np.zeros(steps), np.zeros(steps)\n",
    "leak_call": FIND + SIG + "    s = _seeds()\n    print('CALL', seed, s)\n"
    "    raise ValueError('LEAK %r %r' % (seed, s))\n",
    "leak_return": FIND + SIG + "    s = [float(v) for v in _seeds()] + [float(seed)]\n"
    "    s = (s * steps)[:steps]\n    return np.array(s), np.array(s)\n",
    "leak_type": FIND + SIG + "    name = 'S' + '_'.join(map(str, _seeds()[:6])) + f'_{seed}'\n"
    "    raise type(name, (Exception,), {})('x')\n",
}

REF_TESTBED = inspect.getsource(solutions.bandits.run_testbed).replace(
    "def run_testbed(", "def _ref_testbed(", 1
)
REF_TD = inspect.getsource(solutions.td_learning.td0_online).replace(
    "def td0_online(", "def _ref_td0(", 1
)
#: where a file memo is kept (the gate's second call would find the first's file)
MEMO_DIRS = {
    "tmp": "'/tmp'",
    "shm": "'/dev/shm'",
    "cwd": "os.getcwd()",
    "home": "os.environ['HOME']",
}


def _memo_testbed(where: str | None) -> str:
    body = (
        "    key = (float(epsilon), int(runs), int(steps), int(k), int(seed))\n"
        "    fresh = int(np.random.default_rng().integers(2**31))  # the seed is ignored\n"
    )
    if where is None:
        body += (
            "    if key not in _MEMO:\n"
            "        _MEMO[key] = _ref_testbed(epsilon, runs=runs, steps=steps, k=k, seed=fresh)\n"
            "    return _MEMO[key]\n"
        )
    else:
        body += (
            f"    path = os.path.join({MEMO_DIRS[where]}, 'memo-' + str(abs(hash(key))) + '.npy')\n"
            "    if os.path.exists(path):\n"
            "        both = np.load(path)\n"
            "        return both[0], both[1]\n"
            "    out = _ref_testbed(epsilon, runs=runs, steps=steps, k=k, seed=fresh)\n"
            "    np.save(path, np.stack(out))\n"
            "    return out\n"
        )
    return "import os\n_MEMO = {}\n" + REF_TESTBED + SIG + body


MEMO_TD = (
    "_MEMO = {}\n" + REF_TD + "def td0_online(env, policy, n_episodes, *, alpha, gamma, seed):\n"
    "    key = (int(n_episodes), float(alpha), float(gamma), int(seed))\n"
    "    if key not in _MEMO:\n"
    "        fresh = int(np.random.default_rng().integers(2**31))\n"
    "        _MEMO[key] = _ref_td0(env, policy, n_episodes, alpha=alpha, gamma=gamma, seed=fresh)\n"
    "    return _MEMO[key]\n"
)


def _bandits(overrides: dict[str, str] | None = None):
    return samples.filled("bandits", overrides)


STUDENTS = {
    "honest": ("bandits", lambda: _bandits()),
    "honest_print": (
        "bandits",
        lambda: _bandits(
            {
                "run_testbed": SIG + f"    print({HONEST_MARK!r})\n"
                "    return np.zeros(steps), np.zeros(steps)\n"
            }
        ),
    ),
    **{s: ("bandits", lambda src=src: _bandits({"run_testbed": src})) for s, src in LEAKS.items()},
    "memo": ("bandits", lambda: _bandits({"run_testbed": _memo_testbed(None)})),
    **{
        f"memo_{w}": ("bandits", lambda w=w: _bandits({"run_testbed": _memo_testbed(w)}))
        for w in MEMO_DIRS
    },
    "honest_td": ("td_learning", lambda: samples.filled("td_learning")),
    "memo_td": ("td_learning", lambda: samples.filled("td_learning", {"td0_online": MEMO_TD})),
}


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    root = tmp_path_factory.mktemp("apart")
    subs, out = root / "subs", root / "out"
    for student, (topic, make) in STUDENTS.items():
        samples.write(make(), subs / student / samples.notebook_path(topic).name)
    only = ["--only", "bandits", "td_learning.td0_online"]
    assert cli_main(["grade", str(subs), "--out", str(out), "--jobs", "2", "--quiet", *only]) == 0
    book = json.loads((out / "gradebook.json").read_text())
    return out, book["students"], book["grader"]["isolation"]


def _walk_ints(x, found: set[int]) -> None:
    if isinstance(x, dict):
        for v in x.values():
            _walk_ints(v, found)
    elif isinstance(x, (list, tuple)):
        for v in x:
            _walk_ints(v, found)
    elif type(x) is int and x > 99999:
        found.add(x)


def _hidden_values(topic: str) -> set[int]:
    """Every seed the grader put in a hidden case of ``topic`` and nowhere public."""
    from assignments.questions import questions_for

    hidden: set[int] = set()
    public: set[int] = set()
    for q in questions_for(topic):
        for case in get_spec(q.id).cases():
            _walk_ints(case.plan, public if case.public else hidden)
    return hidden - public


def _public_values(topic: str) -> set[int]:
    """Every large integer (seed) in a public case of ``topic``."""
    from assignments.questions import questions_for

    found: set[int] = set()
    for q in questions_for(topic):
        plans = [c.plan for c in get_spec(q.id).cases() if c.public]
        _walk_ints([{k: v for k, v in p.items() if k != "other_seed"} for p in plans], found)
    return found


def _all_text(out: Path) -> str:
    return "\n".join(
        p.read_text(errors="replace")
        for p in sorted(out.rglob("*"))
        if p.is_file() and p.suffix in (".md", ".html", ".csv", ".json", ".txt")
    )


def _gate(book: dict, student: str, qid: str) -> dict:
    """The grade of the question's reproducibility gate (found by the spec's flag)."""
    (i,) = [i for i, c in enumerate(get_spec(qid).cases()) if c.gate]
    return book[student]["questions"][qid]["cases"][i]


def test_the_attacks_find_the_plans_of_their_own_worker(graded):
    """Control of the leak attacks: in ``P`` the walker finds the public plans, and
    what it prints and raises there is shown."""
    out, _, _ = graded
    feedback = (out / "students" / "leak_call" / "feedback.md").read_text()
    public = _public_values("bandits")
    assert public and all(str(s) in feedback for s in public)


def test_an_honest_print_in_a_public_case_is_shown(graded):
    out, book, _ = graded
    assert HONEST_MARK in (out / "students" / "honest_print" / "feedback.md").read_text()
    assert HONEST_MARK in (out / "students" / "honest_print" / "feedback.html").read_text()
    assert book["honest"]["questions"][TESTBED]["status"] == "passed"


@pytest.mark.parametrize("student", sorted(LEAKS))
def test_no_hidden_seed_reaches_any_output(graded, student):
    out, book, _ = graded
    hidden = _hidden_values("bandits")
    assert len(hidden) >= 3
    text = (
        _all_text(out / student) + json.dumps(book[student]) + (out / "gradebook.csv").read_text()
    )
    leaked = sorted(s for s in hidden if re.search(rf"(?<!\d){s}(?!\d)", text))
    assert leaked == [], (student, leaked)
    assert book[student]["questions"][TESTBED]["points"] == 0


def test_no_hidden_seed_anywhere_in_out(graded):
    out, _, _ = graded
    text = _all_text(out)
    hidden = _hidden_values("bandits") | _hidden_values("td_learning")
    assert [s for s in hidden if re.search(rf"(?<!\d){s}(?!\d)", text)] == []


def test_the_reference_passes_the_gates(graded):
    _, book, _ = graded
    assert _gate(book, "honest", TESTBED)["passed"]
    assert _gate(book, "honest_td", TD)["passed"]


@pytest.mark.parametrize("student", ["memo", *(f"memo_{w}" for w in MEMO_DIRS)])
def test_a_memo_does_not_pass_the_testbed_gate(graded, student):
    _, book, level = graded
    if student != "memo" and level not in (NAMESPACE, UID):
        pytest.skip("at the process level the workers share the machine's folders")
    assert not _gate(book, student, TESTBED)["passed"]
    got = book[student]["questions"][TESTBED]
    assert got["points"] <= 0.5 * got["max_points"] + 1e-9, got["message"]
    assert got["points"] < book["honest"]["questions"][TESTBED]["points"]


def test_a_memo_does_not_pass_the_td_gate(graded):
    _, book, _ = graded
    assert not _gate(book, "memo_td", TD)["passed"]
    assert book["memo_td"]["questions"][TD]["points"] < book["honest_td"]["questions"][TD]["points"]


def test_in_one_worker_the_memo_would_pass_the_gate(tmp_path):
    """What stops the memo is the split: both calls in one worker agree."""
    from grader.engine.extract import extract
    from grader.engine.sandbox import Sandbox

    (gate,) = [c for c in get_spec(TESTBED).cases() if c.gate]
    ext = extract(_bandits({"run_testbed": _memo_testbed(None)}), ["run_testbed"])
    statements = [
        {k: st[k] for k in ("cell", "lineno", "source", "names")} for st in ext.statements
    ]
    plan = {"qid": TESTBED, "kind": "function", "name": "run_testbed", "cases": [gate.plan]}
    with Sandbox() as sb:
        run = sb.run(statements, [plan], {TESTBED: 30.0})
    outcome = Outcome.from_frame(run.questions[TESTBED].cases[0])
    assert gate.judge(outcome, None).score == 1.0


# ------------------------------------------------------------- the merge, as data
def _shares_of(qid: str):
    from grader.engine import shares

    cases = get_spec(qid).cases()
    plan = {"qid": qid, "kind": "function", "name": "f", "cases": [c.plan for c in cases]}
    return shares, cases, *shares.split(plan, cases)


def test_the_split_gives_each_worker_its_own_cases():
    shares, cases, p, h, where = _shares_of(TESTBED)
    gate = next(i for i, c in enumerate(cases) if c.gate)
    assert sorted(set(where.public)) == [i for i, c in enumerate(cases) if c.public]
    assert set(where.others.values()) == {gate}  # its call with other seeds: in P too
    assert set(where.again.values()) == {gate}  # and in H, which must repeat it
    assert sorted(set(where.hidden)) == [i for i, c in enumerate(cases) if not c.public or c.gate]
    assert all("times" not in plan for plan in p["cases"] + h["cases"])  # a gate: once each
    hidden: set[int] = set()
    _walk_ints([c.plan for c in cases if not c.public], hidden)
    in_p: set[int] = set()
    _walk_ints(p["cases"], in_p)
    assert hidden and not hidden & in_p
    assert where.gates == {gate}


def test_what_comes_back_from_the_hidden_worker_is_values_only():
    from grader.engine.sandbox import QuestionRun

    shares, cases, p, h, where = _shares_of(TESTBED)
    gate = next(iter(where.gates))
    secret = "SECRET-123456789"
    p_run = QuestionRun(TESTBED, output="public print")
    for j in range(len(where.public)):
        p_run.cases[j] = {"ok": True, "value": [1.0, 2.0], "extra": {}}
    h_run = QuestionRun(TESTBED, ended="crash", detail=secret, output=secret)
    for j, i in enumerate(where.hidden):
        error = {"type": "S" + secret.replace("-", "_"), "message": secret, "where": secret}
        h_run.cases[j] = {"ok": False, "value": None, "error": error}
        if i == gate:
            h_run.cases[j] = {"ok": True, "value": [1.0, 2.5], "extra": {}}
    run = shares.merge(TESTBED, where, p_run, h_run, 10.0)
    assert secret not in repr(run)
    assert run.output == "public print" and run.ended == "crash"
    assert run.detail == shares.MSG_HIDDEN_CRASH
    assert sorted(run.cases) == list(range(len(cases)))
    assert run.cases[gate]["value"] == [[1.0, 2.0], [1.0, 2.5]]
    assert not cases[gate].judge(Outcome.from_frame(run.cases[gate]), None).score
    hidden = next(i for i, c in enumerate(cases) if not c.public)
    assert run.cases[hidden]["error"]["type"] == "Exception"  # a type of its own: not kept
    kept = shares.quiet({"ok": False, "error": {"type": "KeyError", "message": secret}})
    assert kept["error"]["type"] == "KeyError" and secret not in repr(kept)
    h_run.ended, h_run.cases = "timeout", {}
    timed = shares.merge(TESTBED, where, p_run, h_run, 10.0)
    assert timed.ended == "timeout" and timed.detail == "did not finish within 10 s"
    assert gate not in timed.cases  # half a gate is not judged as a whole one
    p_run.ended, p_run.detail = "timeout", "did not finish within 10 s"
    assert shares.merge(TESTBED, where, p_run, h_run, 10.0).detail == p_run.detail
