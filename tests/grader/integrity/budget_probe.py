"""One notebook graded in a process of its own, which then reports what it cost.

    python budget_probe.py TOPIC SOURCES_JSON [--no-frame-budget]

prints one JSON line: every question's points, status and message, the frame
budgets' counts of both shares, and the process's peak resident memory (MiB).
``tests/grader/integrity/test_grader_budget.py`` runs it, so that the grader's
memory for one notebook is measured apart from the test process's own.
"""

from __future__ import annotations

import json
import resource
import sys

from grader.authoring import samples
from grader.engine.intake import TopicNotebook
from grader.engine.notebook import grade_notebook
from grader.engine.sandbox import Sandbox, apart, frames


def main(argv: list[str]) -> None:
    topic, sources = argv[0], json.loads(argv[1])
    if "--no-frame-budget" in argv:  # the grader before the budget, for comparison
        frames.FrameBudget.__init__.__defaults__ = (10**12, 10**12, 0, 0, "")
    counted: list[tuple[int, int]] = []
    run_share = apart.run_share

    def counting(*args, **kwargs):
        result = run_share(*args, **kwargs)
        counted.append((result.budget.bytes, result.budget.items))
        return result

    apart.run_share = counting
    with Sandbox() as sandbox:
        nb = samples.filled(topic, sources)
        grade = grade_notebook(TopicNotebook(topic, "probe.ipynb", nb, None), None, sandbox)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024
    questions = {q: [g.points, g.status, g.message] for q, g in grade.questions.items()}
    print(json.dumps({"questions": questions, "shares": counted, "peak_mib": peak}))


if __name__ == "__main__":
    main(sys.argv[1:])
