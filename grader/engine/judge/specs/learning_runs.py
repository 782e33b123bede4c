"""Specs of topic 05, part two: ``q_learning`` and ``sarsa``, judged by their recorded runs.

Parts of each run's case: the returned Q equals the update rule replayed over the
run's own transitions (``rtol = 1e-7``; or, where the run called the student's own
update, the reference's loop over what that update answered: :mod:`.callee_tables`);
the number of greedy actions (with respect to the replayed Q at each step) matches
epsilon-greedy (exact Poisson-binomial mean and variance, 5 sigma; a wrong
``epsilon_greedy`` the run followed is that callee's: :mod:`.callee_runs`); complete,
once-seeded episodes; and, for Q-learning on CliffWalking, the greedy policy's exact
value from the start is optimal (-13).
"""

from __future__ import annotations

from grader.engine.judge import check
from grader.engine.judge.codec import EnvArg
from grader.engine.judge.specs import callee_runs, callee_tables, callees, stats, traces
from grader.engine.judge.specs.base import Case, Outcome, call, gate_case, hidden_seed
from grader.engine.judge.specs.public import grader_arg, selfcheck_public

#: how far below the optimum the greedy policy's start value may be
OPTIMAL_SLACK = {"CliffWalking-v1": 1e-6}


# ------------------------------------------------------------------------ learning
def learning_judge(
    env: EnvArg,
    n: int,
    alpha: float,
    gamma: float,
    eps: float,
    seed: int,
    rule: str,
    value_check: str | None,
):
    caller = "q_learning.q_learning" if rule == "Q-learning" else "q_learning.sarsa"

    def judge(outcome: Outcome, expected) -> check.Verdict:
        if not outcome.ok:
            credit = None
            if traces.stopped_by_grader(outcome.extra):
                credit = callee_runs.stopped(caller, outcome, env, alpha, gamma, eps, rule)
                found = callee_tables.stopped_credit(caller, outcome, env, alpha, gamma, eps, seed)
                credit = credit or (callees.credited(found) if found is not None else None)
            return credit or check.raised(outcome.error or {})
        run = traces.consistent_run(outcome, env)
        if isinstance(run, check.Verdict):
            return run
        trace, P, R, term = run
        shape = P.shape[:2]
        # the reference rule first, then the common mistakes, so that the behaviour is
        # judged against the tables the student's own run built (each mistake once)
        # (each replayed only when needed: a correct table matches the first)
        if rule == "Q-learning":
            replays = [
                lambda: traces.replay_q(trace, shape, alpha, gamma),
                lambda: traces.replay_sarsa(trace, shape, alpha, gamma),
            ]
        else:
            replays = [
                lambda: traces.replay_sarsa(trace, shape, alpha, gamma),
                lambda: traces.replay_sarsa(trace, shape, alpha, gamma, target="max"),
            ]
        first = replays[0]()
        parts = []
        link = None
        v = traces.table_verdict(outcome.value, first[0], "Q", rule, len(trace.steps))
        # the loop right for what the student's own update did: the update's mistake
        update = None
        if not v.passed:
            update = callee_tables.update_credit(caller, outcome, trace, shape, alpha, gamma)
            v = callees.credited(update[0]) if update is not None else v
        v.label = "update rule"
        parts.append((3.0, v))
        own = (update[1], 1) if update is not None else None
        own = own or traces.own_rows(
            outcome.value, (first if i == 0 else r() for i, r in enumerate(replays))
        )
        if own is None:
            v = traces.not_judged()
        else:
            flags, probs = callee_runs.epsilon_greedy_probe(trace, own[0], eps)
            v = traces.greedy_rate(trace, flags, probs, eps)
            if not v.passed:  # the run took what its epsilon_greedy answered: its mistake
                actions = [st[1] for st in trace.steps]
                link = callee_runs.followed(
                    caller, outcome.extra, actions, own[0], eps, len(trace.resets)
                )
                v = callees.credited(link) if link is not None else v
            if own[1]:
                v.message += traces.MSG_OWN_TABLES
        v.label = "behaviour"
        parts.append((1.0, v))
        v = traces.check_episodes(trace, n, seed, env)
        v.label = "episodes"
        parts.append((1.0, v))
        if value_check is not None:
            slack = OPTIMAL_SLACK.get(env.env_id, 0.0) if value_check == "optimal" else 1e9
            v = traces.greedy_policy_check(outcome.value, env, gamma, slack)
            if not v.passed and link is not None:  # explored as its callee chose
                v = callees.credited(link)
            elif not v.passed and update is not None:  # learned as its update built
                v = callees.credited(update[0])
            v.label = "greedy policy"
            parts.append((2.0, v))
        return check.combine(parts)

    return judge


def learning_setups(rule: str):
    """(env, n_episodes, alpha, gamma, epsilon, value check, public) per case."""
    big = {"max_episode_steps": 10_000}
    cliff = EnvArg.of("CliffWalking-v1", record=True)
    cross = EnvArg.of("rlcourse/Cross-v0", record=True, noise=0.0, **big)
    grid = EnvArg.of("rlcourse/GridWorld4x3-v0", record=True, **big)
    # SARSA's greedy policy is not judged by value: with these settings the reference's
    # own greedy policy loops forever in 15% of seeds (its Q is exact by the replay)
    first = "optimal" if rule == "Q-learning" else None
    return [
        # (SARSA's table is judged by the replay alone: a shorter run shows it as well)
        (cliff, 100 if rule == "Q-learning" else 50, 0.5, 1.0, 0.1, first, False),
        (grid, 100, 0.2, 0.9, 0.2, None, False),
        (cross, 50, 0.5, 0.9, 1.0, None, False),
    ]


def _public_learning(rule: str):
    """The self-check's runs: its seeded pair is the gate, its CliffWalking run is judged
    by the replay of the run (and, for Q-learning, by its greedy policy's value)."""

    def judge_for(entry, plan: dict) -> Case:
        env, n = (grader_arg(a, record=True) for a in entry.inputs.args)
        kw = entry.inputs.kwargs
        if plan.get("times") == 2:
            case = gate_case(
                entry.name,
                plan,
                stats.same_twice_judge(
                    "Q", "seed the first env.reset and your rng with the seed you were given"
                ),
            )
            case.judge = _gate_stopped(case.judge)
            return case
        value = "optimal" if rule == "Q-learning" and env.env_id in OPTIMAL_SLACK else None
        return Case(
            entry.name,
            plan,
            learning_judge(
                env, n, kw["alpha"], kw["gamma"], kw["epsilon"], kw["seed"], rule, value
            ),
            public=True,
            weight=2.0,
            expect=lambda ref: None,
        )

    return judge_for


#: a gate whose run the grader stopped: not judged (one cause: the stop is charged, or
#: credited to the update that caused it, in the cases whose runs show it)
MSG_GATE_STOPPED = (
    "not judged: the grader stopped this run at its step cap, so it shows nothing about "
    "seeding; the other cases say why it did not end"
)


def _gate_stopped(judge):
    """The gate, not judged when the grader stopped its run at the step cap: a run that
    never ends shows nothing about seeding, and why it never ends (an update that copies
    the table, episodes that never stop) is judged, once, in the cases of the question
    or of the update it calls."""

    def gate(outcome: Outcome, expected) -> check.Verdict:
        if not outcome.ok and traces.stopped_by_grader(outcome.extra):
            return check.ok(message=MSG_GATE_STOPPED)
        return judge(outcome, expected)

    return gate


def learning_cases(qid: str, variant: int, rule: str) -> list[Case]:
    cases = selfcheck_public(qid, _public_learning(rule), record=True)
    for i, (env, n, alpha, gamma, eps, value, public) in enumerate(learning_setups(rule)):
        seed = hidden_seed(qid, variant, i)
        label = (
            f"{env.env_id}, n_episodes = {n}, alpha = {alpha}, gamma = {gamma}, "
            f"epsilon = {eps}, seed = {seed}"
        )
        cases.append(
            Case(
                label,
                call(env, n, alpha=alpha, gamma=gamma, epsilon=eps, seed=seed),
                learning_judge(env, n, alpha, gamma, eps, seed, rule, value),
                public=public,
                weight=2.0,
                expect=lambda ref: None,
                hidden_label=f"{env.env_id}, epsilon = {eps}",
            )
        )
    return cases
