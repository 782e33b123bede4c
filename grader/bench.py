"""Benchmarks (``python -m grader bench``): machine-dependent, so never part of the tests.

Timings are reported as ratios against a baseline measured in the same run, since
the machines this runs on are shared and noisy.
"""

from __future__ import annotations

import time

import numpy as np

from assignments.seeding import make_rng
from solutions import bandits


def testbed_plain_loop(
    epsilon: float, *, runs: int, steps: int, k: int = 10, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """The same algorithm as :func:`solutions.bandits.run_testbed`, one run and one step
    at a time, as the book's pseudocode reads (the baseline)."""
    rng = make_rng(seed)
    reward_sum = np.zeros(steps)
    optimal_count = np.zeros(steps)
    for _ in range(runs):
        q_star = rng.normal(size=k)
        best = int(np.argmax(q_star))
        Q, N = np.zeros(k), np.zeros(k)
        for t in range(steps):
            a = bandits.epsilon_greedy(Q, epsilon, rng)
            r = q_star[a] + rng.standard_normal()
            bandits.update_sample_average(Q, N, a, r)
            reward_sum[t] += r
            optimal_count[t] += a == best
    return reward_sum / runs, optimal_count / runs


def _best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def run_benchmarks(*, runs: int = 200, steps: int = 1000) -> int:
    """Time the vectorised testbed against the plain loop and print the ratio."""
    plain = _best_of(lambda: testbed_plain_loop(0.1, runs=runs, steps=steps), repeats=2)
    vector = _best_of(lambda: bandits.run_testbed(0.1, runs=runs, steps=steps), repeats=5)
    print(f"run_testbed, {runs} runs x {steps} steps, epsilon = 0.1 (best of several)")
    print(f"  plain per-run, per-step loop : {plain:8.3f} s  (baseline)")
    print(f"  vectorised run_testbed       : {vector:8.3f} s")
    print(f"  speed-up                     : {plain / vector:8.1f}x")
    return 0
