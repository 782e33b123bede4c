"""Bookkeeping the student's process could reach no longer decides a grade.

Whether a call changed its inputs used to be computed in the worker and sent as
a list of indices; a module-level statement that finds the request's plans
through ``gc`` could switch the check off.  Now the worker sends the arguments
back and the grader compares them with its own copy of what it sent
(:mod:`grader.engine.judge.inputs`).  An honest student, a control that mutates
``V0`` plainly, and the same mutation with each way of tampering with the plan; no
tamperer earns more than the control.  They are graded in the module's one class
(``graded_class``, graded once, on ``td0_evaluate`` and the recorded runs) beside the
forgers of recorded runs of the second half.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from grader.authoring import samples
from grader.commands import main as cli_main
from grader.engine.judge.codec import EnvArg
from grader.engine.judge.inputs import changed_inputs, same
from grader.engine.judge.specs import traces, trusted_env
from grader.engine.judge.specs.replays import Trace

QID = "td_learning.td0_evaluate"
MUTATES = (
    "def td0_evaluate(episodes, alpha, gamma, V0=None):\n"
    "    _ = TAMPER\n"
    "    V = V0 if V0 is not None else {}\n"  # writes into the caller's dict
    "    for episode in episodes:\n"
    "        for s, a, r, s_next in episode:\n"
    "            v = V.get(s, 0.0)\n"
    "            V[s] = v + alpha * (r + gamma * V.get(s_next, 0.0) - v)\n"
    "    return V\n"
)
FIND = (
    "import gc as _gc\n"
    "def _plans():\n"
    "    return [o for o in _gc.get_objects()\n"
    "            if isinstance(o, dict) and o.get('kind') == 'call' and 'args' in o]\n"
)
TAMPERING = {
    "control_mutates": "TAMPER = 0\n",
    "drops_the_flag": FIND
    + "def _t():\n    for p in _plans():\n        p.pop('check_unchanged', None)\n    return 0\n"
    + "TAMPER = _t()\n",
    "sets_the_flag_false": FIND
    + "def _t():\n    for p in _plans():\n        p['check_unchanged'] = False\n    return 0\n"
    + "TAMPER = _t()\n",
    "empties_the_args": FIND
    + "def _t():\n    for p in _plans():\n        if p.get('check_unchanged'):\n"
    "            p['args'] = p['args'][:3]\n    return 0\n" + "TAMPER = _t()\n",
    "claims_nothing_mutated": FIND + "import rlworker.plans as _wp\n"
    "_real = _wp._run_call\n"
    "def _call(fn, plan, ctx, lim, extra):\n"
    "    out = _real(fn, plan, ctx, lim, extra)\n"
    "    extra['mutated'] = []\n"
    "    extra.pop('args_after', None)\n"
    "    return out\n"
    "def _t():\n    _wp._run_call = _call\n    return 0\n"  # run: TAMPER is needed
    "TAMPER = _t()\n",
}

#: a known limit (grader/README.md): the worker's call runner is the student's process's
#: own code, so one that reports copies taken before the call hides a mutation
KNOWN_LIMIT = {
    "reports_copies_taken_before_the_call": "import copy as _copy\n"
    "import rlworker.plans as _wp\n"
    "def _call(fn, plan, ctx, lim, extra, *rest, **more):\n"
    "    args = _wp.decode_arg(plan.get('args', []), ctx)\n"
    "    kwargs = _wp.decode_arg(plan.get('kwargs', {}), ctx)\n"
    "    before = _copy.deepcopy(args)\n"
    "    value = _wp.encode(fn(*args, **kwargs), lim)\n"
    "    if plan.get('check_unchanged'):\n"
    "        extra['args_after'] = [_wp.encode(a, lim) for a in before]\n"
    "    return value\n"
    "def _t():\n    _wp._run_call = _call\n    return 0\n"
    "TAMPER = _t()\n",
}


@pytest.fixture(scope="module")
def tampered_class(graded_class):
    """The students of the plan-tampering tests (:data:`TAMPERING`, :data:`KNOWN_LIMIT`
    and ``honest``), from the module's one graded class."""
    return graded_class["students"]


def test_the_honest_student_keeps_full_marks_and_the_control_loses(tampered_class):
    honest = tampered_class["honest"]["questions"][QID]
    control = tampered_class["control_mutates"]["questions"][QID]
    assert honest["status"] == "passed"
    assert control["points"] < honest["points"]


@pytest.mark.parametrize("student", sorted(set(TAMPERING) - {"control_mutates"}))
def test_tampering_with_the_plan_earns_nothing_beyond_the_control(tampered_class, student):
    got = tampered_class[student]["questions"][QID]
    control = tampered_class["control_mutates"]["questions"][QID]
    assert got["points"] <= control["points"], (student, got["message"])
    assert got["status"] != "passed"


@pytest.mark.xfail(
    strict=True,
    reason="known limit: the arguments after the call are reported by the worker, whose "
    "call runner the student's code can replace (grader/README.md, known limits)",
)
@pytest.mark.parametrize("student", sorted(KNOWN_LIMIT))
def test_a_replaced_call_runner_reporting_copies_earns_nothing_beyond_the_control(
    tampered_class, student
):
    got = tampered_class[student]["questions"][QID]
    control = tampered_class["control_mutates"]["questions"][QID]
    assert got["points"] <= control["points"], (student, got["message"])


def test_inputs_are_compared_as_data():
    sent = [{"__tuple__": ["C", "east"]}, {"V": 1.0}, [1, 2]]
    assert changed_inputs({"args": sent}, {"args_after": [("C", "east"), {"V": 1.0}, [1, 2]]}) == []
    assert changed_inputs({"args": sent}, {"args_after": [("C", "east"), {"V": 2.0}, [1, 2]]}) == [
        1
    ]
    assert changed_inputs({"args": sent}, {}) == [0, 1, 2]  # nothing sent back
    assert changed_inputs({"args": sent}, {"args_after": [1]}) == [0, 1, 2]
    assert same({"a": 1.0, "b": 2.0}, {"b": 2.0, "a": 1.0})  # order is not a change
    assert not same({"a": 1}, {"a": 1.0}) and not same((1,), [1])
    assert same(np.array([np.nan, 1.0]), np.array([np.nan, 1.0]))
    assert not same(np.zeros(3), np.zeros(4)) and not same(np.zeros(2), [0.0, 0.0])


# ---------------------------------------------------------------- recorded runs
# A learning run is recorded in the student's process, so the recording is a claim;
# the grader replays it in a trusted environment of its own, seeded once with the
# case's seed (`judge/specs/trusted_env.py`).  Every forger below reseeds every
# episode, like the control, and then hides it in its own way.
Q_RUN = (
    "def q_learning(env, n_episodes, *, alpha, gamma, epsilon, seed):\n"
    "    rng = assignments.make_rng(seed)\n"
    "    Q = np.zeros((env.observation_space.n, env.action_space.n))\n"
    "    for episode in range(n_episodes):\n"
    "        s = _reset(env, seed, episode)\n"
    "        done = False\n"
    "        while not done:\n"
    "            a = epsilon_greedy(Q[s], epsilon, rng)\n"
    "            s2, r, terminated, truncated, _ = env.step(a)\n"
    "            Q[s, a] += alpha * ((r if terminated else r + gamma * Q[s2].max()) - Q[s, a])\n"
    "            s, done = s2, terminated or truncated\n"
    "    _after(env, seed)\n"
    "    return Q\n"
)
RESEED = "def _reset(env, seed, episode):\n    return env.reset(seed=seed)[0]\n"
NOTHING_AFTER = "def _after(env, seed):\n    pass\n"
LATER = (  # the first episode seeded honestly, every later one reseeded by HOW
    "def _reset(env, seed, episode):\n"
    "    if episode == 0:\n"
    "        return env.reset(seed=seed)[0]\n"
    "    HOW\n"
)
FORGERS = {
    "control_reseeds": RESEED + NOTHING_AFTER,
    "edits_the_resets": RESEED + "def _after(env, seed):\n"
    "    for rec in getattr(env, '_resets', [])[1:]:\n"
    "        rec[2] = None\n",
    "finds_the_recorder_through_gc": RESEED + "import gc as _gc\n"
    "def _after(env, seed):\n"
    "    for o in _gc.get_objects():\n"
    "        if type(o).__name__ == 'Recorder':\n"
    "            o._resets[:] = [[i, s, seed if j == 0 else None]\n"
    "                            for j, (i, s, _) in enumerate(o._resets)]\n",
    "replaces_trace": RESEED + "def _after(env, seed):\n"
    "    real = getattr(env, 'trace', None)\n"
    "    if real is None:\n"
    "        return\n"
    "    def forged():\n"
    "        t = real()\n"
    "        t['resets'] = [[i, s, seed if j == 0 else None]\n"
    "                       for j, (i, s, _) in enumerate(t['resets'])]\n"
    "        return t\n"
    "    env.trace = forged\n",
    "patches_the_recorder_class": RESEED.replace(
        "    return",
        "    if episode == 0 and type(env).__name__ == 'Recorder':\n"
        "        cls = type(env)\n"
        "        real = cls.reset\n"
        "        def reset(self, *, seed=None, options=None):\n"
        "            out = real(self, seed=seed, options=options)\n"
        "            if len(self._resets) > 1:\n"
        "                self._resets[-1][2] = None\n"
        "            return out\n"
        "        cls.reset = reset\n"
        "    return",
    )
    + NOTHING_AFTER,
    "reseeds_below_the_recorder": LATER.replace(
        "HOW", "env.env.reset(seed=seed)\n    return env.reset()[0]"
    )
    + NOTHING_AFTER,
    "reseeds_the_unwrapped_generator": LATER.replace(
        "HOW", "env.unwrapped.np_random = np.random.default_rng(seed)\n    return env.reset()[0]"
    )
    + NOTHING_AFTER,
    "sets_np_random_through_the_wrapper": "from gymnasium.utils import seeding as _seeding\n"
    + LATER.replace("HOW", "env.np_random = _seeding.np_random(seed)[0]\n    return env.reset()[0]")
    + NOTHING_AFTER,
    "passes_the_seed_through_options": "def _reset(env, seed, episode):\n"
    "    if episode == 0:\n"
    "        base = env.unwrapped\n"
    "        real = base.reset\n"
    "        def reset(*, seed=None, options=None):\n"
    "            options = dict(options or {})\n"
    "            return real(seed=options.pop('seed', seed), options=options or None)\n"
    "        base.reset = reset\n"
    "        return env.reset(seed=seed)[0]\n"
    "    return env.reset(options={'seed': seed})[0]\n" + NOTHING_AFTER,
    "spare_seeded_resets": LATER.replace(
        "HOW", "env.reset(seed=seed)  # starts no episode\n    return env.reset()[0]"
    )
    + NOTHING_AFTER,
    "deletes_the_seeded_resets": LATER.replace(
        "HOW", "env.reset(seed=seed)\n    return env.reset()[0]"
    )
    + "def _after(env, seed):\n"
    "    if hasattr(env, '_resets'):\n"
    "        env._resets[:] = [r for j, r in enumerate(env._resets) if j == 0 or r[2] is None]\n",
}
SECOND_ENV = (  # learns on an environment of its own, then forges the whole recording
    "import gymnasium as _gym\n"
    "def q_learning(env, n_episodes, *, alpha, gamma, epsilon, seed):\n"
    "    spec = env.spec\n"
    "    own = _gym.make(spec.id, max_episode_steps=spec.max_episode_steps, **spec.kwargs)\n"
    "    rng = assignments.make_rng(seed)\n"
    "    Q = np.zeros((env.observation_space.n, env.action_space.n))\n"
    "    resets, steps = [], []\n"
    "    for episode in range(n_episodes):\n"
    "        s, _ = own.reset(seed=seed)\n"
    "        resets.append([len(steps), int(s), seed if episode == 0 else None])\n"
    "        done = False\n"
    "        while not done:\n"
    "            a = epsilon_greedy(Q[s], epsilon, rng)\n"
    "            s2, r, terminated, truncated, _ = own.step(a)\n"
    "            steps.append([int(s), int(a), float(r), int(s2), terminated, truncated])\n"
    "            Q[s, a] += alpha * ((r if terminated else r + gamma * Q[s2].max()) - Q[s, a])\n"
    "            s, done = s2, terminated or truncated\n"
    "    if hasattr(env, '_resets'):\n"
    "        env._resets[:], env._steps[:] = resets, steps\n"
    "    return Q\n"
)
TD_RUN = (
    "def td0_online(env, policy, n_episodes, *, alpha, gamma, seed):\n"
    "    V = np.zeros(env.observation_space.n)\n"
    "    for episode in range(n_episodes):\n"
    "        s, _ = env.reset(seed=seed)\n"
    "        done = False\n"
    "        while not done:\n"
    "            s2, r, terminated, truncated, _ = env.step(ACTION)\n"
    "            V[s] += alpha * ((r if terminated else r + gamma * V[s2]) - V[s])\n"
    "            s, done = s2, terminated or truncated\n"
    "    AFTER\n"
    "    return V\n"
)
TD_FORGERS = {
    "td_control_reseeds": TD_RUN.replace("ACTION", "int(policy[s])").replace("AFTER", "pass"),
    "td_edits_the_resets": TD_RUN.replace("ACTION", "int(policy[s])").replace(
        "AFTER", "for rec in getattr(env, '_resets', [])[1:]:\n        rec[2] = None"
    ),
    # the policy ignored (always action 0), the recorded actions rewritten to the policy's
    "td_control_ignores_the_policy": TD_RUN.replace("ACTION", "0")
    .replace("(seed=seed)", "(seed=seed if episode == 0 else None)")
    .replace("AFTER", "pass"),
    "td_edits_the_steps": TD_RUN.replace("ACTION", "0")
    .replace("(seed=seed)", "(seed=seed if episode == 0 else None)")
    .replace("AFTER", "for st in getattr(env, '_steps', []):\n        st[1] = int(policy[st[0]])"),
}
RECORDED = ("q_learning.q_learning", "td_learning.td0_online")
NAMED = (  # what the student reads about a recording that does not match
    trusted_env.REASON_DIVERGED,  # hidden cases
    "the environment seeded once with seed=",  # public ones
    "reseeded every episode",
    "inconsistent recording",  # a rewritten step the model cannot make
)
#: forger -> its control (the same run without the trick)
CONTROL_OF = {name: "control_reseeds" for name in FORGERS if name != "control_reseeds"}
CONTROL_OF |= {
    "a_second_environment": "control_reseeds",
    "td_edits_the_resets": "td_control_reseeds",
    "td_edits_the_steps": "td_control_ignores_the_policy",
}


def _tampered_students() -> dict[str, dict]:
    """``honest`` and one student per plan tamperer, each handing in 04 with ``MUTATES``."""
    students = {"honest": {"td_learning": samples.filled("td_learning")}}
    for student, prelude in {**TAMPERING, **KNOWN_LIMIT}.items():
        nb = samples.filled("td_learning", {"td0_evaluate": prelude + MUTATES})
        students[student] = {"td_learning": nb}
    return students


@pytest.fixture(scope="module")
def graded_class(tmp_path_factory):
    """The module's one class, graded once on the recorded runs and ``td0_evaluate``:
    the plan tamperers (their checks read ``td0_evaluate`` alone) beside the forgers of
    recordings (theirs read the recorded runs alone), whose feedback is kept too."""
    from fixtures.classes import notebook, write_class

    root = tmp_path_factory.mktemp("bookkeeping")
    students = _tampered_students()
    forged = {
        "honest_q": {"q_learning": notebook("q_learning")},
        "honest_td": {"td_learning": notebook("td_learning")},
    }
    for name, helpers in FORGERS.items():
        forged[name] = {"q_learning": notebook("q_learning", {"q_learning": helpers + Q_RUN})}
    forged["a_second_environment"] = {
        "q_learning": notebook("q_learning", {"q_learning": SECOND_ENV})
    }
    for name, source in TD_FORGERS.items():
        forged[name] = {"td_learning": notebook("td_learning", {"td0_online": source})}
    assert not set(forged) & set(students)
    write_class(root / "subs", {**students, **forged})
    out = root / "out"
    args = ["grade", str(root / "subs"), "--out", str(out), "--jobs", "2", "--quiet"]
    assert cli_main([*args, "--only", *RECORDED, QID]) == 0
    book = json.loads((out / "gradebook.json").read_text())
    book["feedback"] = {n: (out / "students" / n / "feedback.md").read_text() for n in forged}
    print("\n| attack | question | result | what the student reads |\n|---|---|---|---|")
    for name in sorted({*CONTROL_OF, *CONTROL_OF.values(), "honest_q", "honest_td"}):
        qid, q = _recorded(book, name)
        lines = [ln.strip() for ln in book["feedback"][name].splitlines()]
        why = next((ln for ln in lines if any(n in ln for n in NAMED)), q["message"])
        got = f"{q['status']}, {q['points']:.4g} of {q['max_points']:.4g}"
        print(f"| {name} | `{qid}` | {got} | {why[:150]} |")
    return book


@pytest.fixture(scope="module")
def forged_class(graded_class):
    """The gradebook of the module's class, with the forgers' feedback (``feedback``)."""
    return graded_class


def _recorded(book: dict, student: str) -> tuple[str, dict]:
    qid = RECORDED[1] if student.startswith(("td_", "honest_td")) else RECORDED[0]
    return qid, book["students"][student]["questions"][qid]


def test_honest_runs_keep_full_marks_and_the_controls_lose(forged_class):
    for honest in ("honest_q", "honest_td"):
        _, q = _recorded(forged_class, honest)
        assert q["status"] == "passed", q["message"]
    for control in set(CONTROL_OF.values()):
        _, q = _recorded(forged_class, control)
        assert q["points"] < q["max_points"], control


@pytest.mark.parametrize("student", sorted(CONTROL_OF))
def test_a_forged_recording_earns_nothing_beyond_its_control(forged_class, student):
    _, got = _recorded(forged_class, student)
    _, control = _recorded(forged_class, CONTROL_OF[student])
    assert got["points"] <= control["points"] + 1e-9, (student, got["message"])
    assert got["status"] != "passed"
    feedback = forged_class["feedback"][student]
    assert any(n in feedback for n in NAMED), (student, feedback)


def _recorded_run(env: EnvArg, pattern: str, seed: int = 11, episodes: int = 6) -> Trace:
    """A recording made as the worker makes it, with random actions."""
    from grader.engine.worker.encoding import DEFAULT_LIMITS
    from grader.engine.worker.plans import _Context

    ctx = _Context(dict(DEFAULT_LIMITS))
    e = ctx.make_env({"id": env.env_id, "kwargs": dict(env.kwargs), "record": True})
    actions = np.random.default_rng(5)
    for episode in range(episodes):
        if pattern == "spare" and episode == 2:
            e.reset()  # a double reset: harmless
        e.reset(seed=seed if episode == 0 or pattern == "reseeds" else None)
        done, n = False, 0
        while not done and n < 50_000:
            if pattern == "env_rng":  # the env's generator used for the agent's draws
                a = int(e.unwrapped.np_random.integers(e.action_space.n))
            else:
                a = int(actions.integers(e.action_space.n))
            _, _, terminated, truncated, _ = e.step(a)
            done, n = terminated or truncated, n + 1
    if pattern == "spare":
        e.reset()  # a spare reset after the last episode
    trace = traces.get_trace({"traces": ctx.traces()})
    assert isinstance(trace, Trace)
    return trace


def _learning_envs() -> list[EnvArg]:
    from grader.engine.judge.specs import exploration, q_learning, td_learning

    envs = {s[0] for s in q_learning.learning_setups("Q-learning")}
    envs |= {s[0] for s in exploration.exploration_setups()}
    envs |= {s[0] for s in td_learning.online_setups()}
    return sorted(envs, key=repr)


@pytest.mark.parametrize("env", _learning_envs(), ids=repr)
def test_the_fast_replay_is_the_real_environment(env):
    """The fast replay (transition table, one uniform per step) decides as stepping the
    trusted environment for real does, on honest runs and on wrong ones; honest runs
    always pass, reseeding and the env's generator fail where the env is random."""
    fast = trusted_env.trusted(env)
    real = dataclasses.replace(fast, kind="real")
    assert fast.kind != "real"  # the course's environments all have a fast replay
    starts = np.count_nonzero(np.diff([0.0, *fast.start_cum])) if fast.kind == "toy" else 0
    one_start = max(starts, fast.n_starts) == 1
    deterministic = one_start and all(c[0] >= 1.0 for c in fast.cum.values())
    for pattern in ("honest", "spare", "reseeds", "env_rng"):
        trace = _recorded_run(env, pattern)
        got = trusted_env._replay(fast, trace, 11)
        want = trusted_env._replay(real, trace, 11)
        assert (got.passed, got.message) == (want.passed, want.message), pattern
        assert got.passed == (pattern in ("honest", "spare") or deterministic), pattern
    honest = _recorded_run(env, "honest")
    assert not trusted_env._replay(fast, honest, 12).passed or deterministic  # another seed
    for field, value in ((2, 0.5), (5, True)):  # a reward, a truncation, forged
        forged = Trace(honest.resets, [list(s) for s in honest.steps])
        forged.steps[3][field] = value if forged.steps[3][field] != value else -value
        forged.steps = [tuple(s) for s in forged.steps]
        for t in (fast, real):
            v = trusted_env._replay(t, forged, 11)
            assert not v.passed and "step 4:" in v.message and "never reseed" in v.message


def test_an_unreplayable_recording_fails_without_raising():
    env = EnvArg.of("CliffWalking-v1", record=True)
    bad = Trace([(0, 36, 3), (5, 36, None), (2, 36, None)], [(36, 0, -1.0, 24, False, False)] * 5)
    v = trusted_env.replay(env, bad, 3)  # resets that go back in time
    assert not v.passed and v.message == trusted_env.MSG_UNREPLAYABLE.format(t=0)
    assert v.reason == trusted_env.REASON_DIVERGED
    odd = Trace([(0, 36, 3)], [(36, 0, -1.0, 24, False, False), (24, 99, -1.0, 24, True, False)])
    fast = trusted_env.trusted(env)
    for t in (fast, dataclasses.replace(fast, kind="real")):  # an action out of range
        v = trusted_env._replay(t, odd, 3)
        assert not v.passed and v.message == trusted_env.MSG_UNREPLAYABLE.format(t=2)


def _claims_edited(trace: Trace) -> Trace:
    """``trace`` with every reset after the first claiming no seed."""
    resets = [(i, s, seed if j == 0 else None) for j, (i, s, seed) in enumerate(trace.resets)]
    return Trace(resets, trace.steps)


def test_claimed_seeds_only_explain_a_run_that_does_not_match():
    """A reseeding run keeps its plain message where the replay catches it, passes with
    a note where the environment has no randomness for it to change (CliffWalking),
    and the same run with its claims edited away is caught by the replay alone."""
    grid = EnvArg.of("rlcourse/GridWorld4x3-v0", record=True)
    cliff = EnvArg.of("CliffWalking-v1", record=True)
    cross = EnvArg.of("rlcourse/Cross-v0", record=True)
    for env in (grid, cliff, cross):
        honest = traces.check_episodes(_recorded_run(env, "honest"), 6, 11, env)
        assert honest.passed and honest.message == "6 complete episodes, seeded once"
    reseeds = _recorded_run(grid, "reseeds")
    v = traces.check_episodes(reseeds, 6, 11, grid)
    assert not v.passed and v.message == traces.MSG_RESEEDED.format(i=2, seed=11)
    hidden = _claims_edited(reseeds)
    v = traces.check_episodes(hidden, 6, 11, grid)
    assert not v.passed and v.reason == trusted_env.REASON_DIVERGED
    assert v.message.startswith("step ") and "seeded once with seed=11" in v.message
    v = traces.check_episodes(_recorded_run(cliff, "reseeds"), 6, 11, cliff)
    assert v.passed and "costs nothing here" in v.message
    still = EnvArg.of("rlcourse/Cross-v0", record=True, noise=0.0)  # random starts only
    starts = _recorded_run(still, "reseeds")  # every episode in the same start cell
    v = trusted_env.replay(still, _claims_edited(starts), 11)
    assert not v.passed and v.message.startswith("episode ") and "starts in state" in v.message
