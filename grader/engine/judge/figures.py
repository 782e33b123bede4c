"""What a learning question's figure shows, as plain data, made where the values are.

The judge is the one place that holds both the student's decoded result and the
reference's for a case, so the data of the feedback's figures is taken here, once
per public case (a hidden case's inputs and expected values never reach the
feedback), and stored in the case's grade (``CaseGrade.plot``, plain JSON).  The
report (:mod:`grader.engine.report.plots`) draws it only for the questions where
the student lost points.

Each figure kind below recognises the cases it can draw by their content (the
world a table belongs to, the environment a run was made in), never by their
position in the case list:

* ``values``: a state-value table of the 4x3 world (``mc_evaluate`` and
  ``td0_evaluate`` on the lecture's trials, ``td0_online`` on the 4x3 world), the
  student's beside the reference's;
* ``qvalues``: a Q table of the 4x3 world (``q_value_iteration`` on the lecture's
  world) beside Q*;
* ``greedy``: a Q table learned on CliffWalking (``q_learning``, ``sarsa``,
  ``q_learning_exploration``): its greedy values and actions beside Q*'s.

Every number is clipped to :data:`CLIP` (a ``nan`` drawn as 0 and said so): a value
of 1.7e308 must not break a figure, let alone a grade.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache
from typing import Any

import numpy as np

from grader.engine.judge.codec import EnvArg, decode

#: the largest magnitude a figure draws; larger values (and inf) are drawn at it
CLIP = 1e6
WORLD_4X3 = "rlcourse/GridWorld4x3-v0"
CLIFF = "CliffWalking-v1"
#: the questions that get a figure, and its kind (see the module's docstring)
FIGURES = {
    "direct_evaluation.mc_evaluate": "values",
    "td_learning.td0_evaluate": "values",
    "td_learning.td0_online": "values",
    "q_learning.q_value_iteration": "qvalues",
    "q_learning.q_learning": "greedy",
    "q_learning.sarsa": "greedy",
    "exploration.q_learning_exploration": "greedy",
}


def clipped(values: Any) -> tuple[list, bool]:
    """``values`` as a nested list of finite floats within ``±CLIP``; True if any
    value had to be changed (not a number, infinite or beyond the clip)."""
    a = np.asarray(values, dtype=float)
    fixed = np.clip(np.nan_to_num(a, nan=0.0, posinf=CLIP, neginf=-CLIP), -CLIP, CLIP)
    return fixed.tolist(), bool(np.any(fixed != a))


@cache
def _grid():
    return EnvArg.of(WORLD_4X3).make().unwrapped


def _grid_vector(table: Any) -> list[float | None] | None:
    """A 4x3 value table (a dict keyed by cell labels, or an array per state) as one
    value per state, ``None`` where the dict has no entry; None if it is not one."""
    env = _grid()
    n = len(env.labels)
    if isinstance(table, Mapping):
        if not table or not all(isinstance(k, tuple) and k in env.labels for k in table):
            return None
        out: list[float | None] = [None] * n
        for k, v in table.items():
            if not isinstance(v, int | float | np.floating | np.integer) or isinstance(v, bool):
                return None
            out[env.state_of(k)] = float(v)
        return out
    if isinstance(table, np.ndarray) and table.shape in ((n,), (n - 1,)):
        if not np.issubdtype(table.dtype, np.number):
            return None
        return [float(x) for x in table]
    return None


def _clip_vector(v: list[float | None]) -> tuple[list[float | None], bool]:
    known = [x for x in v if x is not None]
    fixed, changed = clipped(known)
    it = iter(fixed)
    return [None if x is None else next(it) for x in v], changed


def _env(x: Any) -> EnvArg | None:
    """An environment argument of a plan (decoded, or still its ``__env__`` form)."""
    if isinstance(x, EnvArg):
        return x
    spec = x.get("__env__") if isinstance(x, dict) else None
    if isinstance(spec, dict) and isinstance(spec.get("id"), str):
        return EnvArg.of(spec["id"], **dict(spec.get("kwargs") or {}))
    return None


def _env_of(plan: dict) -> EnvArg | None:
    return next((e for e in map(_env, decode(plan.get("args", []))) if e is not None), None)


def _reference_run(qid: str, plan: dict) -> Any:
    from grader.engine.judge.specs import get_spec
    from grader.engine.judge.specs.base import run_reference

    out = run_reference(get_spec(qid).reference(), plan)
    return out.value if out.ok else None


def _values(qid: str, plan: dict, value: Any, expected: Any) -> dict | None:
    if qid == "td_learning.td0_online":
        env = _env_of(plan)
        if env is None or env.env_id != WORLD_4X3:
            return None
        expected = _reference_run(qid, plan)
    ref = _grid_vector(expected)
    if ref is None:
        return None
    yours = _grid_vector(value)
    data = {"kind": "values", "world": WORLD_4X3, "reference": _clip_vector(ref)[0]}
    if yours is not None:
        data["yours"], data["clipped"] = _clip_vector(yours)
    return data


def _qvalues(qid: str, plan: dict, value: Any, expected: Any) -> dict | None:
    from assignments.mdp import model_from_env

    env = _grid()
    n = len(env.labels)
    if not isinstance(expected, np.ndarray) or expected.shape != (n, 4):
        return None
    args = decode(plan.get("args", []))
    P = np.asarray(model_from_env(env)[0])
    if not args or not isinstance(args[0], np.ndarray) or args[0].shape != P.shape:
        return None
    if not np.allclose(args[0], P):  # a 12-state model that is not the 4x3 world
        return None
    data = {"kind": "qvalues", "world": WORLD_4X3, "reference": clipped(expected)[0]}
    if _is_table(value, expected.shape):
        data["yours"], data["clipped"] = clipped(value)
    return data


def _greedy(qid: str, plan: dict, value: Any, expected: Any) -> dict | None:
    from grader.engine.judge.specs import traces
    from solutions.q_learning import q_value_iteration

    env = _env_of(plan)
    if env is None or env.env_id != CLIFF:
        return None
    P, R, _term, _start = traces.model(env)
    gamma = float(decode(plan.get("kwargs", {})).get("gamma", 1.0))
    q_star = q_value_iteration(P, R, gamma)
    data = {"kind": "greedy", "world": CLIFF, "gamma": gamma, "reference": clipped(q_star)[0]}
    if _is_table(value, q_star.shape):
        data["yours"], data["clipped"] = clipped(value)
    return data


def _is_table(value: Any, shape: tuple[int, ...]) -> bool:
    return (
        isinstance(value, np.ndarray)
        and value.shape == shape
        and np.issubdtype(value.dtype, np.number)
    )


_KINDS = {"values": _values, "qvalues": _qvalues, "greedy": _greedy}


def call_text(qid: str, plan: dict, limit: int = 300) -> str:
    """A public case's call as the student would write it (its arguments described as
    the messages describe values), or "" where it cannot be said."""
    from grader.engine.judge.check import fmt
    from grader.engine.judge.codec import RngArg

    def arg(x: Any) -> str:
        env = _env(x)
        if env is not None:
            kw = "".join(f", {k}={v!r}" for k, v in env.kwargs)
            return f"gym.make({env.env_id!r}{kw})"
        if isinstance(x, dict) and set(x) == {"__rng__"}:
            return f"make_rng({x['__rng__']})"
        return f"make_rng({x.seed})" if isinstance(x, RngArg) else fmt(x)

    try:
        if plan.get("kind") != "call":
            return ""
        args, kwargs = decode(plan.get("args", [])), decode(plan.get("kwargs", {}))
        text = ", ".join([*map(arg, args), *(f"{k}={arg(v)}" for k, v in kwargs.items())])
    except Exception:  # noqa: BLE001 -- only shown: never worth a grade
        return ""
    text = f"{qid.split('.', 1)[1]}({text})"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def figure_data(qid: str, case: Any, outcome: Any, expected: Any) -> dict | None:
    """The figure data of one public case of ``qid``, or None when the question has no
    figure or this case is not one it draws.  Never raises: a figure is an extra, and
    its failure must never touch a grade (it is simply left out)."""
    kind = FIGURES.get(qid)
    if kind is None or not case.public or case.gate or case.plan.get("times", 1) != 1:
        return None
    try:
        value = outcome.value if outcome is not None and outcome.ok else None
        data = _KINDS[kind](qid, case.plan, value, expected)
    except Exception:  # noqa: BLE001 -- an extra: its failure is no one's grade
        return None
    if data is not None:
        data["case"] = case.label
    return data
