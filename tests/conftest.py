"""The whole suite grades with one fixed course secret (the hidden cases are then the
same on every machine), and never reads or writes a teacher's own secret file."""

import os

os.environ.setdefault("RLGRADER_COURSE_SECRET", "5eed2024c0de0000000000000000c1a5")


#: the slowest test files, measured (each file's tests' setup, call and teardown times of
#: `pytest -n 2 --dist loadfile --durations=0`, summed; issue 20), slowest first: they are
#: started first, so that the two pytest processes of .ci/test (`-n 2 --dist loadfile`:
#: whole files, a module's graded class graded in one process) end together
SLOWEST_FIRST = (
    "tests/notebooks/test_notebooks.py",
    "tests/grader/integrity/test_integrity.py",
    "tests/grader/test_callee_charged_once.py",
    "tests/grader/test_grading_classes.py",
    "tests/grader/integrity/test_bookkeeping.py",
    "tests/grader/integrity/test_grader_process.py",
    "tests/grader/test_cli_pipeline.py",
    "tests/assignments/test_experiments.py",
    "tests/grader/test_release.py",
    "tests/assignments/test_planted_mistakes.py",
    "tests/grader/test_callee_tables.py",
    "tests/grader/integrity/test_jail.py",
    "tests/grader/integrity/test_grader_outputs.py",
    "tests/grader/test_callee_explore_run.py",
    "tests/grader/integrity/test_channels.py",
    "tests/grader/integrity/test_seed_gates.py",
    "tests/grader/test_judged_once.py",
    "tests/grader/test_signals.py",
    "tests/grader/test_gradescope_contract.py",
    "tests/grader/integrity/test_grader_budget.py",
)


def pytest_collection_modifyitems(session, config, items):
    """The files of :data:`SLOWEST_FIRST` first, in that order; a file's own tests, and
    every other file, keep their order (a stable sort)."""
    rank = {path: i for i, path in enumerate(SLOWEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::")[0], len(rank)))
