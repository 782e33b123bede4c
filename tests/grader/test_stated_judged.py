"""What is stated is judged: one public case list for the self-check and the grader."""

from __future__ import annotations

import ast
import copy
import json
import re

import numpy as np
import pytest
from conftest import grade_cli, notebook, write_class

from assignments.questions import QUESTIONS
from assignments.selfcheck import run_checks
from assignments.selfcheck.cases import CASES
from assignments.selfcheck.spec import Expect, Property, Replay
from grader.engine.judge.specs import callees, get_spec, seeds
from grader.engine.judge.specs.base import Outcome
from grader.engine.judge.specs.exploration import HINT_SHIFT
from grader.engine.judge.specs.public import public_plan
from grader.engine.judge.specs.stated import EDGE_WORDS, STATED

#: questions whose public cases are the self-check's list, defined once
SHARED = [
    "exploration.exploration_function",
    "exploration.explore_action",
    "exploration.epsilon_schedule",
    "exploration.ucb_action",
]

DIVIDES_BY_ZERO = """
def epsilon_schedule(t, eps_start, eps_end, decay_steps):
    return max(eps_end, eps_start + (eps_end - eps_start) * t / decay_steps)
"""
LITERAL_BONUS = """
def exploration_function(u, n, k):
    return u + k / n
"""
NO_SQRT = """
def ucb_action(Q, N, t, c):
    N = np.asarray(N, dtype=float)
    if (N == 0).any():
        return int(np.flatnonzero(N == 0)[0])
    return int(np.argmax(np.asarray(Q) + c * np.log(t) / N))
"""


@pytest.mark.parametrize("qid", SHARED)
def test_the_grader_shows_the_self_checks_public_cases(qid):
    grader = [c.label for c in get_spec(qid).cases() if c.public]
    selfcheck = [e.name for e in CASES[qid] if isinstance(e, Expect)]
    assert grader == selfcheck


def _self_check(source: str, qid: str):
    namespace = {"np": np}
    exec(source, namespace)  # noqa: S102 -- a fixture of the kit's own
    (result,) = run_checks([qid], namespace).results
    return result


@pytest.fixture(scope="module")
def book(tmp_path_factory):
    root = tmp_path_factory.mktemp("stated")
    students = {
        "divides_by_zero": {
            "exploration": notebook("exploration", {"epsilon_schedule": DIVIDES_BY_ZERO})
        },
        "literal_bonus": {
            "exploration": notebook("exploration", {"exploration_function": LITERAL_BONUS})
        },
        "no_sqrt": {"exploration": notebook("exploration", {"ucb_action": NO_SQRT})},
    }
    subs = write_class(root / "subs", students)
    return grade_cli(subs, root / "out", "--jobs", "1", "--only", *SHARED)


def test_decay_steps_zero_is_judged_where_the_docstring_states_it(book):
    q = book["students"]["divides_by_zero"]["questions"]["exploration.epsilon_schedule"]
    assert q["points"] < 1.0
    failed = [c for c in q["cases"] if not c["passed"]]
    assert any(c["public"] and c["label"] == "decay_steps = 0: eps_end at once" for c in failed)
    assert any(not c["public"] for c in failed)
    assert not _self_check(DIVIDES_BY_ZERO, "exploration.epsilon_schedule").passed


def test_the_literal_bonus_is_told_about_the_shift(book):
    q = book["students"]["literal_bonus"]["questions"]["exploration.exploration_function"]
    failed = [c for c in q["cases"] if not c["passed"]]
    assert failed and all(c.get("hint") == HINT_SHIFT for c in failed if c["public"])
    assert "n + 1" in HINT_SHIFT and "untried" in HINT_SHIFT


def test_a_public_ucb_case_needs_the_square_root(book):
    q = book["students"]["no_sqrt"]["questions"]["exploration.ucb_action"]
    public = [c for c in q["cases"] if c["public"] and not c["passed"]]
    assert [c["label"] for c in public] == [
        "the square root matters (without it the other arm wins)"
    ]
    assert not _self_check(NO_SQRT, "exploration.ucb_action").passed


WRITES_INTO_EPISODES = """
def mc_evaluate(episodes, gamma=1.0, first_visit=False):
    sums, counts = {}, {}
    for ep in episodes:
        G = 0.0
        for t in reversed(range(len(ep))):
            G = ep[t][2] + gamma * G
            ep[t] = (*ep[t][:4], G)  # G_t written into the caller's episode
        seen = set()
        for s, _a, _r, _s2, G in ep:
            if first_visit and s in seen:
                continue
            seen.add(s)
            sums[s] = sums.get(s, 0.0) + G
            counts[s] = counts.get(s, 0) + 1
    return {s: sums[s] / counts[s] for s in sums}
"""


def test_the_rule_on_episodes_is_stated_checked_by_the_self_check_and_hinted_right(tmp_path):
    from grader.authoring import samples
    from grader.engine.judge.specs.base import HINT_COPY_EPISODES

    stub = next(
        c.source
        for c in samples.stub_notebook("direct_evaluation").cells
        if "def mc_evaluate(" in c.source
    )
    assert "Leave the episodes passed in unchanged" in stub
    result = _self_check(WRITES_INTO_EPISODES, "direct_evaluation.mc_evaluate")
    assert not result.passed
    nb = notebook("direct_evaluation", {"mc_evaluate": WRITES_INTO_EPISODES})
    subs = write_class(tmp_path / "subs", {"s": {"direct_evaluation": nb}})
    book = grade_cli(subs, tmp_path / "out", "--only", "direct_evaluation.mc_evaluate")
    q = book["students"]["s"]["questions"]["direct_evaluation.mc_evaluate"]
    hints = {c.get("hint") for c in q["cases"] if not c["passed"]}
    assert hints == {HINT_COPY_EPISODES}
    assert "dict(episodes)" not in HINT_COPY_EPISODES


def test_a_large_dict_shows_its_first_difference_not_its_size():
    from grader.engine.judge import check

    want = {f"s{i}": float(i) for i in range(10)}
    got = {**want, "s3": 9.0}
    v = check.close_mapping(got, want, rtol=1e-9, atol=1e-12)
    assert (v.message, v.expected, v.got) == (
        "V['s3']: expected 3.0, got 9.0",
        "V['s3'] = 3.0",
        "V['s3'] = 9.0",
    )
    missing = check.close_mapping(
        {k: v for k, v in want.items() if k != "s5"}, want, rtol=0, atol=0
    )
    assert (missing.expected, missing.got) == ("V['s5'] = 5.0", "V['s5'] = missing")
    small = check.close_mapping({"a": 1.0}, {"a": 2.0}, rtol=0, atol=0)
    assert (small.expected, small.got) == ("{'a': 2.0}", "{'a': 1.0}")


# ------------------------------------------------ one list; what is stated is judged

FUNCTIONS = [q.id for q in QUESTIONS if q.kind == "function"]
#: not yet one list: its public runs are the grader's own (its self-check compares exact
#: tables, which a correct implementation counting the visit after the target fails)
NOT_SHARED = {"exploration.q_learning_exploration"}


def _flat(text: str) -> str:
    return " ".join(text.split())


def _docstrings() -> dict[str, str]:
    from grader.authoring import samples

    found = {}
    for topic in {q.topic for q in QUESTIONS}:
        for cell in samples.stub_notebook(topic).cells:
            if cell.cell_type != "code" or "def " not in cell.source:
                continue
            for node in ast.parse(cell.source).body:
                if isinstance(node, ast.FunctionDef):
                    found[f"{topic}.{node.name}"] = _flat(ast.get_docstring(node) or "")
    return found


DOCS = _docstrings()


def _shared(qid: str) -> list:
    return [e for e in CASES[qid] if public_plan(e) is not None]


def _labels(qid: str) -> set[str]:
    cases = get_spec(qid).cases()
    return {c.label for c in cases if c.public} | {c.hidden_label for c in cases if not c.public}


@pytest.mark.parametrize("qid", [q for q in FUNCTIONS if q not in NOT_SHARED])
def test_one_public_list_for_the_self_check_and_the_grader(qid):
    """The grader's public cases are the self-check's cases (those the grader can run),
    in the same order, with the same inputs."""
    grader = [c for c in get_spec(qid).cases() if c.public]
    shared = _shared(qid)
    assert [c.label for c in grader] == [e.name for e in shared]
    for case, entry in zip(grader, shared, strict=True):
        # the gate's own mark, and the callees the worker records (specs/callees.py)
        inputs = {k: v for k, v in case.plan.items() if k not in (seeds.KEY, callees.WATCH)}
        assert inputs == public_plan(
            entry, unchanged=bool(case.plan.get("check_unchanged")), record=_records(case.plan)
        ), case.label
    own = [e.name for e in CASES[qid] if e not in shared]
    assert all(isinstance(e, Property) for e in CASES[qid] if e.name in own), own
    assert all(not isinstance(e, Replay) for e in CASES[qid] if e.name in own), own


def _records(plan: dict) -> bool:
    return '"record": true' in json.dumps(plan)


def _uncovered(qid: str, doc: str) -> list[str]:
    """What a docstring states that no grader case judges (or a table entry gone stale)."""
    problems = []
    stated = {_flat(k): v for k, v in STATED.get(qid, {}).items()}
    for phrase, label in stated.items():
        if phrase not in doc:
            problems.append(f"{qid}: {phrase!r} is no longer in the docstring")
        if label not in _labels(qid):
            problems.append(f"{qid}: no grader case {label!r} for {phrase!r}")
    for sentence in re.split(r"(?<=[.;:])\s+", doc.split("Graded as")[0]):
        if EDGE_WORDS.search(sentence) and not any(
            p in sentence or sentence in p or _overlaps(p, sentence) for p in stated
        ):
            problems.append(f"{qid}: the docstring states {sentence!r}; which case judges it?")
    return problems


@pytest.mark.parametrize("qid", FUNCTIONS)
def test_every_stated_edge_case_has_a_grader_case(qid):
    assert _uncovered(qid, DOCS[qid]) == []


def test_an_edge_case_stated_without_a_case_is_found():
    """Attack: a sentence stating an edge case that no case judges; a table entry whose
    case is gone.  Control: the real docstring."""
    qid = "bandits.update_sample_average"
    assert _uncovered(qid, DOCS[qid]) == []
    doc = DOCS[qid].replace("Graded as", "An empty Q is returned unchanged. Graded as")
    (problem,) = _uncovered(qid, doc)
    assert "An empty Q" in problem
    STATED[qid] = {"Only entry `action` changes": "no such case"}
    try:
        assert any("no grader case" in p for p in _uncovered(qid, DOCS[qid]))
    finally:
        del STATED[qid]


def _overlaps(phrase: str, sentence: str) -> bool:
    return any(word in sentence for word in (phrase[:20], phrase[-20:]))


def _unchanged_cases(qid: str) -> list:
    return [
        c
        for c in get_spec(qid).cases()
        if c.plan.get("check_unchanged") and not c.plan.get("in_place")
    ]


@pytest.mark.parametrize("qid", FUNCTIONS)
def test_every_rule_the_grader_enforces_is_stated_and_self_checked(qid):
    doc = DOCS[qid]
    cases = get_spec(qid).cases()
    if any(c.plan.get("in_place") for c in get_spec(qid).cases()):  # "in place" judged
        assert "in place" in doc, f"{qid}: the in-place rule is not stated"
    if _unchanged_cases(qid):  # the grader enforces "leave your inputs alone"
        assert re.search(r"unchanged|[Dd]o not change", doc), f"{qid}: the rule is not stated"
        assert any(
            isinstance(e, Property) and e.inputs is not None and e.inputs.unchanged
            for e in CASES[qid]
        ), f"{qid}: the self-check does not check that the inputs are left unchanged"
    if any(_records(c.plan) for c in cases):  # the episodes: seeded once, then reset()
        assert "env.reset(seed=seed) before the first" in doc, qid
        assert "env.reset() before the others" in doc or "env.reset() (no seed)" in doc, qid
        assert any(c.gate and c.public for c in cases), f"{qid}: no public seeded pair"


def _kind_hint(value) -> str:
    if isinstance(value, np.ndarray):
        return ".copy()"
    if isinstance(value, dict):
        return "dict("
    return "list("


@pytest.mark.parametrize("qid", sorted({q for q in FUNCTIONS if _unchanged_cases(q)}))
def test_the_copy_hint_fits_the_type_of_the_input(qid):
    """A mutated list is told list(...), a dict dict(...), an array .copy()."""
    from grader.engine.judge.codec import decode

    spec = get_spec(qid)
    for case, want in zip(spec.cases(), spec.expected(), strict=True):
        if not case.plan.get("check_unchanged"):
            continue
        for i, sent in enumerate(case.plan["args"]):
            outcome = Outcome(True, copy.deepcopy(want), {"mutated": [i]})
            verdict = case.judge(outcome, want)
            if verdict.passed:
                continue  # not a protected input
            hints = [verdict.hint] + [getattr(p, "hint", "") for p in verdict.parts]
            assert any(h and _kind_hint(decode(sent)) in h for h in hints), (case.label, i, hints)


CHANGES_Q = """
def epsilon_greedy(Q, epsilon, rng):
    best = np.flatnonzero(Q == Q.max())
    Q[:] = Q[::-1]  # the caller's estimates reversed
    if rng.random() < epsilon:
        return int(rng.integers(Q.size))
    return int(rng.choice(best))
"""
COPIES_Q = """
def epsilon_greedy(Q, epsilon, rng):
    best = np.flatnonzero(Q == Q.max())
    Q = Q.copy()
    Q[:] = Q[::-1]
    if rng.random() < epsilon:
        return int(rng.integers(Q.size))
    return int(rng.choice(best))
"""


def _graded_in_process(source: str, qid: str, label: str):
    from grader.engine import worker
    from grader.engine.judge.inputs import with_inputs_checked

    namespace = {"np": np}
    exec(source, namespace)  # noqa: S102 -- a fixture of the kit's own
    spec = get_spec(qid)
    (i,) = [i for i, c in enumerate(spec.cases()) if c.label == label]
    case = spec.cases()[i]
    out = Outcome.from_frame(
        json.loads(json.dumps(worker.run_plan(namespace[qid.split(".")[1]], case.plan)))
    )
    return case.judge(with_inputs_checked(case.plan, out), spec.expected()[i])


def test_q_left_unchanged_is_judged_by_the_grader_and_the_self_check_alike():
    """Attack: sorting the caller's Q in place; control: the same on a copy."""
    qid, label = "bandits.epsilon_greedy", "Q is left unchanged"
    bad = _graded_in_process(CHANGES_Q, qid, label)
    assert not bad.passed and ".copy()" in (bad.hint + "".join(p.hint for p in bad.parts))
    assert _graded_in_process(COPIES_Q, qid, label).passed
    failing = {c.name for c in _self_check(CHANGES_Q, qid).cases}
    assert label in failing
    assert label not in {c.name for c in _self_check(COPIES_Q, qid).cases}


def _coarse(x):
    """``x`` with every float array in float16 (too coarse for any of the kit's values)."""
    if isinstance(x, np.ndarray) and x.dtype.kind == "f":
        return x.astype(np.float16)
    if isinstance(x, tuple | list) and any(isinstance(v, np.ndarray | list) for v in x):
        return type(x)(_coarse(v) for v in x)
    return x


def _rejects_coarse_floats(qid: str) -> bool:
    spec = get_spec(qid)
    if spec.statistical:  # judged by bands and replays, never against a stored table
        return False
    for case, want in zip(spec.cases(), spec.expected(), strict=True):
        if want is None:
            continue
        v = case.judge(Outcome(True, _coarse(want)), want)
        if any("float16" in (t or "") for t in [v.reason, v.message, *(p.reason for p in v.parts)]):
            return True
    return False


@pytest.mark.parametrize("qid", FUNCTIONS)
def test_the_precision_the_grader_asks_for_is_stated(qid):
    """Where the grader tells a float16 result "use float64", the docstring says float64."""
    if _rejects_coarse_floats(qid):
        assert "float64" in DOCS[qid], f"{qid}: the grader asks for float64; the docstring?"


def test_the_precision_probe_can_fail():
    """Attack: a comparator that rejects float16 (close_array); control: an exact int one."""
    assert _rejects_coarse_floats("td_learning.ema")
    assert not _rejects_coarse_floats("exploration.ucb_action")


def _meddler(reference):
    """A correct function (the reference) that then writes into every input it was given."""

    def fn(*args, **kwargs):
        result = reference(*args, **kwargs)
        for x in args:
            if isinstance(x, np.ndarray) and x.dtype.kind == "f" and x.size:
                x.flat[0] += 1.0
            elif isinstance(x, dict):
                x["__meddled__"] = 0.0
            elif isinstance(x, list) and x and isinstance(x[0], list):
                x[0].append(("x", "x", 0.0, "x"))
        return result

    return fn


UNCHANGED_RULES = [
    (qid, e)
    for qid in FUNCTIONS
    for e in CASES[qid]
    if isinstance(e, Property) and e.inputs is not None and e.inputs.unchanged
]


@pytest.mark.parametrize(("qid", "entry"), UNCHANGED_RULES, ids=[q for q, _ in UNCHANGED_RULES])
def test_the_self_checks_unchanged_rule_catches_a_meddler_with_the_hint_for_its_type(qid, entry):
    """Attack: the reference, writing into its inputs afterwards; control: the reference."""
    reference = get_spec(qid).reference()
    assert entry.run(reference) is None
    failure = entry.run(_meddler(reference))
    assert failure is not None
    args, _ = entry.inputs.values()
    kinds = {_kind_hint(a) for a in args if isinstance(a, np.ndarray | dict | list)}
    assert any(k in failure.hint for k in kinds), (failure.hint, kinds)


# ------------------------------------------------------------- hidden means unknown
def _lecture_inputs() -> dict[str, list[dict]]:
    """The lecture's worked examples as plans: inputs whose answers a student knows."""
    import assignments
    from grader.engine.judge.specs.base import call, sequence
    from solutions.model_based import estimate_model

    T, R = estimate_model(assignments.CROSS_EPISODES)
    td_steps = [[s, r, s2, 0.5, 1.0] for s, _a, r, s2 in assignments.TD_EXAMPLE_STEPS]
    return {
        "bandits.greedy_probability": [call(0.5, 2)],
        "direct_evaluation.mc_evaluate": [call(assignments.CROSS_EPISODES, 1.0)],
        "model_based.evaluate_learned_model": [call(T, R, assignments.CROSS_POLICY, 1.0)],
        "td_learning.td0_update": [sequence([dict(assignments.TD_EXAMPLE_V0)], td_steps)],
        "td_learning.td0_evaluate": [call(assignments.CROSS_EPISODES, 0.5, 1.0)],
    }


def _inputs(plan: dict) -> str:
    from grader.engine.judge.specs.base import _input_key

    return _input_key(plan)


@pytest.mark.parametrize("variant", [0, 1])
def test_no_hidden_case_has_an_input_the_student_knows(variant):
    """A hidden case's answer must not be one the student can know: not a public
    case's input (the self-check shows its answer) and not the lecture's worked
    examples, or returning the known answer blindly earns hidden points."""
    lecture = _lecture_inputs()
    for q in QUESTIONS:
        if q.kind != "function":
            continue
        cases = get_spec(q.id).cases(variant)
        known = {_inputs(c.plan) for c in cases if c.public}
        known |= {_inputs(p) for p in lecture.get(q.id, [])}
        for c in cases:
            if not c.public:
                assert _inputs(c.plan) not in known, (q.id, c.hidden_label)


def test_a_hidden_copy_of_a_public_input_is_dropped_and_a_new_input_kept():
    from grader.engine.judge.specs.base import Case, call, without_known_inputs

    def judge(outcome, expected):
        return None

    public = Case("shown", call(0.5, 2), judge, public=True)
    copy_ = Case("hidden", call(0.5, 2, check_unchanged=True), judge)  # same input
    other = Case("hidden", call(0.25, 3), judge)
    assert without_known_inputs([public, copy_, other]) == [public, other]


@pytest.mark.parametrize("seed", range(5))
def test_the_small_t_ucb_inputs_tell_ln_t_from_its_neighbours(seed):
    """The batch-drawn "small t" inputs of ucb_action: with the lecture's ln t the best
    arm is clear, and ln(t - 1) and ln(t + 1) each choose another arm (checked one input
    at a time, with plain numpy, not the batch code)."""
    from grader.engine.judge.specs.ucb_inputs import small_t_inputs

    found = small_t_inputs(np.random.default_rng(seed), 3, batch=20_000)
    assert len(found) == 3
    for Q, N, t, c in found:
        assert 3 <= len(Q) <= 5 and len(N) == len(Q) and t == int(N.sum()) + 1
        score = {tt: Q + c * np.sqrt(np.log(tt) / N) for tt in (t - 1, t, t + 1)}
        top = np.sort(score[t])[::-1]
        assert top[0] - top[1] > 1e-6 or top[0] == top[1]
        best = int(np.argmax(score[t]))
        assert int(np.argmax(score[t - 1])) != best and int(np.argmax(score[t + 1])) != best
