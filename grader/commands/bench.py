"""Benchmarks (``python -m grader bench``): machine-dependent, so never part of the tests.

Timings are reported as ratios against a baseline measured in the same run, since
the machines this runs on are shared and noisy.
"""

from __future__ import annotations

import os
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


# --------------------------------------------------------------------------- the grader
def _kernel_start_seconds(repeats: int = 3) -> float:
    """Median time to start a Jupyter kernel and see it ready (what nbgrader-style
    graders pay per notebook)."""
    from jupyter_client.manager import KernelManager

    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        km = KernelManager(kernel_name="python3")
        km.start_kernel()
        kc = km.client()
        kc.start_channels()
        kc.wait_for_ready(timeout=60)
        times.append(time.perf_counter() - start)
        kc.stop_channels()
        km.shutdown_kernel(now=True)
    return sorted(times)[len(times) // 2]


def _cpu() -> float:
    """CPU seconds (user + system) of this process and of every child it has reaped."""
    import resource

    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def write_bench_class(subs, students: int) -> None:
    """``students`` distinct correct students (the reference, each notebook's metadata
    naming its student, so no two submissions are the same) under ``subs``."""
    from assignments.questions import NOTEBOOKS, TOPICS
    from grader.authoring import samples

    for i in range(students):
        for topic in TOPICS:
            nb = samples.filled(topic)
            nb.metadata["bench_student"] = i  # distinct submissions
            samples.write(nb, subs / f"student{i:02d}" / NOTEBOOKS[topic])


def run_profile(students: int = 6, jobs: int = 1) -> int:
    """One class of ``students`` distinct correct students graded with the profile on
    (:mod:`grader.engine.profile`): CPU per stage and per question, and the whole run's
    CPU and wall time per student.  At ``--jobs 1`` everything of the grader's runs in
    this process, so every stage is seen; the reference's side is computed before."""
    import tempfile
    from pathlib import Path

    from grader.engine import profile
    from grader.engine.pipeline import grade_class

    with tempfile.TemporaryDirectory(prefix="rlgrader-profile-") as tmp:
        subs = Path(tmp) / "class"
        write_bench_class(subs, students)
        prof = profile.enable()
        try:
            cpu0, wall0 = _cpu(), time.perf_counter()
            book = grade_class(subs, Path(tmp) / "out", jobs=jobs, progress=False)
            cpu, wall = _cpu() - cpu0, time.perf_counter() - wall0
        finally:
            profile.disable()
    print(f"profile of {students} students at --jobs {jobs} (isolation: {book.isolation})")
    for line in profile.report_lines(prof, students):
        print(line)
    print(
        f"whole run: CPU {cpu:.1f} s ({cpu / students:.2f} s per student), "
        f"wall {wall:.1f} s ({wall / students:.2f} s per student)"
    )
    return 0


def run_grading_benchmark(students: int = 6) -> int:
    """``--jobs 2`` against ``--jobs 1`` on one class, and a stub-only notebook against a
    Jupyter kernel start, in one run (figures for the README)."""
    import statistics
    import tempfile
    from pathlib import Path

    from assignments.questions import NOTEBOOKS, TOPICS
    from grader.authoring import samples
    from grader.engine.intake import read_folder
    from grader.engine.pipeline import grade_class, prepare, select_questions
    from grader.engine.student import grade_submission

    qids = select_questions(None)
    prepare(qids)  # expected values are computed once, before timing anything
    with tempfile.TemporaryDirectory(prefix="rlgrader-bench-") as tmp:
        root = Path(tmp)
        subs = root / "class"
        write_bench_class(subs, students)
        stub_dir = root / "stub" / "stubs"
        for topic in TOPICS:
            samples.write(samples.stub_notebook(topic), stub_dir / NOTEBOOKS[topic])
        timings, cpus = {}, {}
        for jobs in (1, 2):
            cpu0, start = _cpu(), time.perf_counter()
            book = grade_class(subs, root / f"out{jobs}", jobs=jobs, progress=False)
            timings[jobs], cpus[jobs] = time.perf_counter() - start, _cpu() - cpu0
        sub = read_folder(stub_dir, "stubs")
        per_notebook = []
        for _ in range(20):
            start = time.perf_counter()
            grade_submission(sub, qids, None)
            per_notebook.append((time.perf_counter() - start) / len(TOPICS))
        stub = statistics.median(per_notebook)
    kernel = _kernel_start_seconds()
    per_student = timings[1] / students
    print(
        f"grading {students} students x {len(TOPICS)} notebooks (the reference, all "
        f"{len(qids)} questions; isolation: {book.isolation})"
    )
    print(
        f"  --jobs 1                     : {timings[1]:8.2f} s  ({per_student:.2f} s per student)"
    )
    print(f"  --jobs 2                     : {timings[2]:8.2f} s")
    for jobs in (1, 2):
        print(
            f"  CPU at --jobs {jobs}              : {cpus[jobs]:8.2f} s  "
            f"({cpus[jobs] / students:.2f} s per student, user + system, every process)"
        )
    print(
        f"  speed-up                     : {timings[1] / timings[2]:8.2f}x on "
        f"{os.cpu_count()} cores"
    )
    print(f"  stub-only notebook           : {1000 * stub:8.2f} ms (no worker is started)")
    print(f"  Jupyter kernel start         : {1000 * kernel:8.0f} ms")
    print(f"  stub-only / kernel start     : {stub / kernel:8.2%}")
    return 0


HELP = "benchmarks (timings as ratios; not part of the tests)"


def add_parser(sub) -> None:
    bench = sub.add_parser("bench", help=HELP)
    bench.add_argument("--runs", type=int, default=200)
    bench.add_argument("--steps", type=int, default=1000)
    bench.add_argument(
        "--grading",
        action="store_true",
        help="benchmark the grader: --jobs 2 against --jobs 1, and a "
        "stub-only submission against starting a Jupyter kernel",
    )
    bench.add_argument(
        "--profile",
        action="store_true",
        help="grade one class with the profile on: CPU per stage (intake, extraction, "
        "worker start, the student's calls, judging, trusted replay, reports, figures) "
        "and per question",
    )
    bench.add_argument("--jobs", type=int, default=1, help="--jobs of the profiled run")
    bench.add_argument(
        "--similarity",
        action="store_true",
        help="time the similarity report of a synthetic class of --students (try 200)",
    )
    bench.add_argument(
        "--students",
        type=int,
        default=6,
        help="class size of the grading or similarity benchmark (default 6)",
    )


def run_similarity_benchmark(students: int) -> int:
    """The similarity report of a synthetic class: wall and CPU time, end to end."""
    import tempfile
    from pathlib import Path

    from grader.commands.similarity import run_similarity
    from grader.similarity.corpus import reference_code, template_hashes
    from grader.similarity.synthetic import write_synthetic_class

    with tempfile.TemporaryDirectory(prefix="rlgrader-bench-similarity-") as tmp:
        out = write_synthetic_class(Path(tmp), students=students)
        reference_code.cache_clear()  # timed cold, as the command runs
        template_hashes.cache_clear()
        cpu, wall = time.process_time(), time.perf_counter()
        line = run_similarity(out)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        size = (out / "similarity.html").stat().st_size
    print(f"similarity report, {students} synthetic students x {len(reference_code())} functions")
    print(f"  {line}")
    print(f"  wall {wall:.1f} s, CPU {cpu:.1f} s (one process), HTML {size / 1e6:.1f} MB")
    return 0


def main(args, parser) -> int:
    if args.profile:
        return run_profile(students=args.students, jobs=args.jobs)
    if args.similarity:
        return run_similarity_benchmark(students=args.students)
    if args.grading:
        return run_grading_benchmark(students=args.students)
    return run_benchmarks(runs=args.runs, steps=args.steps)
