"""Public cases of notebook 01's testbed, ``run_testbed`` (Figure 2.2)."""

from __future__ import annotations

import numpy as np

from assignments.selfcheck.cases.bandits import _CHANCE
from assignments.selfcheck.compare import fmt_value
from assignments.selfcheck.spec import Failure, Inputs, Property, call_text
from assignments.selfcheck.stats import binomial_bounds, count_text

# --------------------------------------------------------------------- run_testbed


def _read_curves(out, steps):
    if not isinstance(out, tuple | list) or len(out) != 2:
        return None, f"{fmt_value(out, 60)} (expected the pair (mean_reward, optimal_fraction))"
    reward, optimal = (np.asarray(x, dtype=float) for x in out)
    for name, arr in (("mean_reward", reward), ("optimal_fraction", optimal)):
        if arr.shape != (steps,):
            return None, f"{name} of shape {arr.shape}"
        if not np.all(np.isfinite(arr)):
            return None, f"{name} contains nan or inf"
    return (reward, optimal), None


_SHAPES_KW = {"runs": 200, "steps": 100, "k": 10, "seed": 1}
_SEED_KW = {"runs": 100, "steps": 50, "k": 5}
_RANDOM_KW = {"runs": 500, "steps": 200, "k": 10, "seed": 5}
_LEARNS_KW = {"runs": 400, "steps": 300, "k": 10, "seed": 6}


def _testbed_shapes(fn):
    kwargs = _SHAPES_KW
    call = call_text("run_testbed", (0.1,), kwargs)
    curves, problem = _read_curves(fn(0.1, **kwargs), 100)
    if problem:
        return Failure(
            call, "two finite arrays of shape (100,)", problem, hint="one value per step"
        )
    _, optimal = curves
    scaled = optimal * 200
    if optimal.min() < 0 or optimal.max() > 1 or not np.allclose(scaled, np.round(scaled)):
        return Failure(
            call,
            "optimal_fraction in [0, 1], a multiple of 1/runs = 1/200 at every step",
            fmt_value(optimal),
            hint="optimal_fraction[t] = (number of runs whose action at step t was optimal) / runs",
        )
    return None


def _testbed_seed(fn):
    kwargs = _SEED_KW
    a = fn(0.1, seed=3, **kwargs)
    b = fn(0.1, seed=3, **kwargs)
    c = fn(0.1, seed=4, **kwargs)
    call = call_text("run_testbed", (0.1,), {**kwargs, "seed": 3})
    same = all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(a, b, strict=True))
    if not same:
        return Failure(
            call + ", twice",
            "the same curves both times",
            "different curves",
            hint="make every random number from make_rng(seed) (problems and rewards included: "
            "BanditBatch(runs, k, rng=rng)); never use np.random directly",
        )
    if all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(a, c, strict=True)):
        return Failure(
            call + " and seed=4",
            "different curves for different seeds",
            "the same curves",
            hint="the seed argument must seed the generator",
        )
    return None


def _testbed_random_play(fn):
    kwargs = _RANDOM_KW
    runs, steps, k = kwargs["runs"], kwargs["steps"], kwargs["k"]
    call = call_text("run_testbed", (1.0,), kwargs)
    curves, problem = _read_curves(fn(1.0, **kwargs), steps)
    if problem:
        return Failure(call, f"two finite arrays of shape ({steps},)", problem)
    reward, optimal = curves
    n = runs * steps
    lo, hi = binomial_bounds(n, 1 / k)
    if not lo <= optimal.sum() * runs <= hi:
        return Failure(
            call,
            f"with epsilon = 1 every arm is equally likely: optimal actions {count_text(n, 1 / k)}",
            f"{optimal.sum() * runs:.0f} optimal actions",
            f"the fraction of optimal actions averages {optimal.mean():.4f}, not about {1 / k} "
            f"({_CHANCE})",
            hint="compare each run's action with the optimal arm of ITS problem "
            "(BanditBatch.optimal_action[i])",
        )
    bound = 5.0 * np.sqrt(1.0 / (k * runs) + 1.0 / n)
    if abs(reward.mean()) > bound:
        return Failure(
            call,
            f"with epsilon = 1 the average reward is about 0 (within +-{bound:.3f})",
            f"average reward {reward.mean():.4f}",
            hint="mean_reward[t] is the reward at step t averaged over the runs",
        )
    return None


def _testbed_learns(fn):
    kwargs = _LEARNS_KW
    call = call_text("run_testbed", (0.1,), kwargs)
    curves, problem = _read_curves(fn(0.1, **kwargs), 300)
    if problem:
        return Failure(call, "two finite arrays of shape (300,)", problem)
    reward, optimal = curves
    late_reward, late_optimal = reward[-100:].mean(), optimal[-100:].mean()
    if late_optimal < 0.5 or late_reward < 0.9:
        return Failure(
            call,
            "learning: over the last 100 steps an optimal action more than half of the time and "
            "an average reward above 0.9 (Figure 2.2 shows about 75% and 1.3 there)",
            f"{100 * late_optimal:.1f}% optimal, average reward {late_reward:.3f}",
            hint="every run keeps its own estimates Q[run, a] and counts N[run, a], updated with "
            "the sample average after every pull",
        )
    return None


#: every property declares its call: the grader judges the same runs against its
#: reference band (and the seeded one for reproducibility)
RUN_TESTBED = [
    Property(
        "shapes and range of the two curves",
        _testbed_shapes,
        inputs=Inputs((0.1,), _SHAPES_KW),
    ),
    Property(
        "a seed repeats a run, another seed does not",
        _testbed_seed,
        inputs=Inputs((0.1,), {**_SEED_KW, "seed": 3}, times=2),
    ),
    Property(
        "epsilon = 1 (random play): 1/k optimal, reward about 0",
        _testbed_random_play,
        inputs=Inputs((1.0,), _RANDOM_KW),
    ),
    Property(
        "epsilon = 0.1 learns the best arm", _testbed_learns, inputs=Inputs((0.1,), _LEARNS_KW)
    ),
]

CASES = {"bandits.run_testbed": RUN_TESTBED}
