"""``python -m grader calibrate``: measure how often a correct solution fails a check.

Every statistical question (``Spec.statistical``) is graded with the reference, in
this process (no sandbox needed: it is our own code), under ``--seeds`` other
variants: each variant reseeds every random argument and hidden input, exactly as
a differently written correct solution would use other random numbers.  Printed
per case: the number of variants the reference failed and the resulting rate
with a 95% upper bound (3/n when there is no failure, the "rule of three").  For
``td0_online`` the largest ``|V - v_pi|`` seen, relative to the tolerance, is
printed too: it is what the tolerance was set from.  A reproducibility gate is not
measured here: it is judged from the extra runs with moved seeds that the grader's
workers make (:mod:`grader.engine.shares`), and the reference passes it in every
graded class of the tests.
"""

from __future__ import annotations

import concurrent.futures
import math
import multiprocessing
from collections import defaultdict

import numpy as np

from grader.engine.judge.specs import all_specs, get_spec
from grader.engine.judge.specs.base import run_reference
from grader.engine.pipeline import select_questions

#: specs whose expectation does not depend on the variant (computing it is costly)
FIXED_EXPECTATION = {"bandits.run_testbed"}


def _td_margin(case, outcome) -> float | None:
    from grader.engine.judge.specs import td_learning, traces

    plan_env = case.plan["args"][0].get("__env__") if case.plan.get("args") else None
    if not plan_env or not isinstance(outcome.value, np.ndarray):
        return None
    from grader.engine.judge.codec import EnvArg

    env = EnvArg.of(plan_env["id"], **plan_env.get("kwargs", {}))
    policy = np.asarray(case.plan["args"][1]["__ndarray__"], dtype=int)
    n = int(case.plan["args"][2])
    gamma = float(case.plan["kwargs"]["gamma"])
    P, R, term, start = traces.model(env)
    v_pi = traces.policy_value(P, R, policy, gamma)
    states = traces.visited_enough(P, start, policy, term, n, td_learning.MIN_VISITS)
    err = np.abs(outcome.value - v_pi)[states]
    return float(err.max() / td_learning.V_PI_TOL[env.env_id]) if err.size else None


def judge_variant(
    qid: str, variant: int
) -> list[tuple[str, float, dict[str, float], float | None]]:
    """``(case label, score, part scores, margin)`` of the reference on one variant."""
    spec = get_spec(qid)
    ref = spec.reference()
    cases = spec.cases(variant)
    expected = spec.expected(0 if qid in FIXED_EXPECTATION else variant)
    out = []
    for case, exp in zip(cases, expected, strict=True):
        if case.gate:  # judged from the grader's runs with moved seeds, which are not made here
            continue
        outcome = run_reference(ref, case.plan)
        v = case.judge(outcome, exp)
        parts = {p.label: p.score for p in v.parts}
        margin = _td_margin(case, outcome) if qid == "td_learning.td0_online" else None
        out.append((case.hidden_label or case.label, v.score, parts, margin))
    spec._cases.pop(variant, None)
    spec._expected.pop(variant, None)
    return out


def _chunk(args: tuple[str, list[int]]):
    qid, variants = args
    return qid, [judge_variant(qid, v) for v in variants]


def run_calibration(seeds: int = 200, only: list[str] | None = None, jobs: int = 2) -> int:
    qids = [s.qid for s in all_specs() if s.statistical]
    if only:
        chosen = set(select_questions(only))
        qids = [q for q in qids if q in chosen]
    for qid in qids:  # expectations of variant 0 before forking
        get_spec(qid).expected(0)
    variants = list(range(1, seeds + 1))
    chunks = [(qid, variants[i : i + 10]) for qid in qids for i in range(0, seeds, 10)]
    results: dict[str, list] = defaultdict(list)
    ctx = multiprocessing.get_context("fork")
    with concurrent.futures.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
        for qid, rows in pool.map(_chunk, chunks):
            results[qid] += rows
    print(f"false-fail rates of the statistical checks: the reference under {seeds} seeds")
    worst_total = 0
    for qid in qids:
        rows = results[qid]
        print(f"\n{qid}")
        n_cases = len(rows[0])
        any_fail = 0
        for i in range(n_cases):
            label = rows[0][i][0]
            fails = sum(r[i][1] < 1.0 - 1e-12 for r in rows)
            margins = [r[i][3] for r in rows if r[i][3] is not None]
            extra = f", max |V - v_pi| = {max(margins):.2f} x tolerance" if margins else ""
            bound = 3 / len(rows) if fails == 0 else _upper(fails, len(rows))
            print(f"  {label[:60]:<60} {fails:>3}/{len(rows)} fail (95% bound {bound:.2%}){extra}")
            part_fails: dict[str, int] = defaultdict(int)
            for r in rows:
                for name, score in r[i][2].items():
                    part_fails[name] += score < 1.0 - 1e-12
            for name, f in part_fails.items():
                if f:
                    print(f"      part {name}: {f} fails")
        any_fail = sum(any(c[1] < 1.0 - 1e-12 for c in r) for r in rows)
        worst_total += any_fail
        print(f"  any case: {any_fail}/{len(rows)}")
    return 0 if worst_total == 0 else 1


def _upper(k: int, n: int) -> float:
    """A 95% upper confidence bound of a binomial rate (Wilson score interval)."""
    p, z = k / n, 1.96
    centre = p + z * z / (2 * n)
    spread = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (centre + spread) / (1 + z * z / n)


HELP = "measure every statistical check's false-fail rate by judging the reference under many seeds"


def add_parser(sub) -> None:
    cal = sub.add_parser("calibrate", help=HELP)
    cal.add_argument("--seeds", type=int, default=200)
    cal.add_argument("--only", nargs="+", metavar="QUESTION_ID")
    cal.add_argument("--jobs", type=int, default=2)


def main(args, parser) -> int:
    return run_calibration(seeds=args.seeds, only=args.only, jobs=args.jobs)
