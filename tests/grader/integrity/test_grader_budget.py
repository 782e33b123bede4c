"""Each submission is read, judged and held under budgets of its own, in the grader's process.

What a submission sends piles up in the grader until its notebook is judged, so
the budgets are per notebook and per share (every worker of its public, or its
hidden, cases), not only per frame or question: bytes and values counted before
they are parsed (:class:`~grader.engine.sandbox.frames.FrameBudget`), the judge's
CPU time per question (:func:`~grader.engine.notebook.judge_within_budget`), the
intake's CPU time per student, and only the chosen notebook validated, with its
outputs dropped first.  Running out is that submission's result with a reason,
never ``grader_error``.  Every attack stands beside an honest control measured
the same way; nothing here reads a clock: memory, values and bytes are counted,
and CPU budgets are the grader's own.
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from assignments.questions import get_question
from grader.authoring import samples
from grader.engine import guard, student, worker
from grader.engine.intake import Submission, match
from grader.engine.intake.read import NotebookFile
from grader.engine.judge.specs import get_spec
from grader.engine.notebook import MSG_JUDGE_BUDGET, judge_within_budget
from grader.engine.sandbox.frames import MSG_BUDGET, FrameBudget, FrameError, split_frames
from grader.engine.sandbox.records import QuestionRun

PROBE = Path(__file__).with_name("budget_probe.py")
#: the grader's process may hold this much for any one notebook (grader/README.md)
NOTEBOOK_MIB = 512


# --------------------------------------------------------------------------- frames
def _stream(*payloads: bytes) -> bytearray:
    return bytearray(b"".join(struct.pack(">I", len(p)) + p for p in payloads))


def test_a_share_budget_counts_values_before_parsing_and_keeps_what_came_first():
    budget = FrameBudget(max_bytes=10**9, max_items=1000)
    honest = json.dumps({"t": "case", "value": list(range(400))}).encode()
    frames = split_frames(_stream(honest, honest), 2**20, budget)
    assert len(frames) == 2 and budget.items >= 800
    with pytest.raises(FrameError) as info:
        split_frames(_stream(honest, honest), 2**20, budget)  # the 4th crosses 1000 values
    assert len(info.value.frames) == 0 and budget.exceeded.startswith(MSG_BUDGET.split("(")[0])
    tiny = json.dumps({"t": "qdone"}).encode()
    with pytest.raises(FrameError):  # once out, every later frame is refused
        split_frames(_stream(tiny), 2**20, budget)


@pytest.mark.parametrize(
    "payload",
    [b"[" + b"{}," * 700 + b"{}]", b"[" + b"[]," * 700 + b"[]]", b"[" + b"0," * 1100 + b"0]"],
)
def test_empty_containers_count_as_values_too(payload):
    budget = FrameBudget(max_bytes=10**9, max_items=1000)
    with pytest.raises(FrameError):
        split_frames(_stream(payload), 2**20, budget)


def test_a_share_budget_counts_bytes():
    budget = FrameBudget(max_bytes=10_000, max_items=10**9)
    text = json.dumps({"t": "case", "value": "x" * 6000}).encode()
    assert len(split_frames(_stream(text), 2**20, budget)) == 1
    with pytest.raises(FrameError):
        split_frames(_stream(text), 2**20, budget)


def _probe(topic: str, sources: dict[str, str]) -> dict:
    out = subprocess.run(
        [sys.executable, str(PROBE), topic, json.dumps(sources)],
        capture_output=True,
        text=True,
        check=True,
        cwd=Path(__file__).resolve().parents[3],
        env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[3])},
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


#: in-bound values that pile up: 1.5 million zeros per case (6 MB frames, under the
#: frame and question caps), from every array- or number-valued function of the topic
ZEROS = "    import numpy\n    return numpy.zeros(1_500_000)\n"
PILE = {
    "transition_probs": "def transition_probs(p):\n" + ZEROS,
    "expected_reward": "def expected_reward(p, rewards):\n" + ZEROS,
    "expected_value_model_free": "def expected_value_model_free(samples):\n" + ZEROS,
}


@pytest.fixture(scope="module")
def probes() -> dict[str, dict]:
    return {"honest": _probe("model_based", {}), "pile": _probe("model_based", PILE)}


def test_the_honest_notebook_earns_full_marks_within_the_budget(probes):
    honest = probes["honest"]
    for qid, (points, status, _message) in honest["questions"].items():
        assert (points, status) == (get_question(qid).points, "passed"), qid
    assert all(items < FrameBudget().max_items / 10 for _bytes, items in honest["shares"])
    assert honest["peak_mib"] < NOTEBOOK_MIB


def test_values_that_pile_up_stop_at_the_share_budget_as_the_students_error(probes):
    pile = probes["pile"]
    assert pile["peak_mib"] < NOTEBOOK_MIB
    for sent, items in pile["shares"]:
        assert sent <= FrameBudget().max_bytes and items <= FrameBudget().max_items + 10**6
    for qid in ("model_based.transition_probs", "model_based.expected_reward"):
        points, status, message = pile["questions"][qid]
        # the notebook's budget, or the worker's own memory limit, whichever comes first
        why = ("more results for this notebook", "crashed")
        assert (points, status) == (0.0, "error") and any(w in message for w in why), message
    assert not any(s == "grader_error" for _p, s, _m in pile["questions"].values())


# --------------------------------------------------------------------------- the judge
QID = "model_based.evaluate_learned_model"


def _run(value=None) -> QuestionRun:
    """The reference's own frames for every case (``value`` in place of its result)."""
    spec = get_spec(QID)
    frames = {}
    for i, case in enumerate(spec.cases()):
        frame = json.loads(json.dumps(worker.run_plan(spec.reference(), case.plan)))
        if value is not None:
            frame["value"] = value
        frames[i] = frame
    return QuestionRun(QID, cases=frames)


MANY_KEYS = {"__dict__": [[k, 0.0] for k in range(100_000)]}  # 0.3 M values a case


def test_judging_past_its_budget_is_the_questions_error_not_the_graders():
    q = get_question(QID)
    honest = judge_within_budget(q, _run(), seconds=0.3)
    assert (honest.status, honest.points) == ("passed", q.points)
    slow = judge_within_budget(q, _run(MANY_KEYS), seconds=0.3)
    assert (slow.status, slow.points) == ("error", 0.0)
    assert slow.message == MSG_JUDGE_BUDGET.format(seconds=0.3)


def test_an_outer_budget_running_out_inside_the_judge_stays_the_graders():
    q = get_question(QID)
    run = _run(MANY_KEYS)
    with pytest.raises(guard.BudgetExceeded), guard.cpu_budget(0.3):
        judge_within_budget(q, run, seconds=100)


# --------------------------------------------------------------------------- intake
def _with_outputs(n: int) -> bytes:
    """The reference's notebook with ``n`` tiny outputs in its first code cell."""
    raw = json.loads(nbformat.writes(samples.filled("bandits")))
    cell = next(c for c in raw["cells"] if c["cell_type"] == "code")
    cell["outputs"] = [{"output_type": "stream", "name": "stdout", "text": "x"}] * n
    return json.dumps(raw).encode()


def test_outputs_are_dropped_before_validation_and_only_the_chosen_is_validated(monkeypatch):
    read = []
    real = match.nbformat.reads

    def counting(text, *args, **kwargs):
        read.append(text)
        return real(text, *args, **kwargs)

    honest = nbformat.writes(samples.filled("bandits")).encode()
    files = [
        NotebookFile("01_bandits.ipynb", _with_outputs(5_000), attempt=3),
        NotebookFile("01_bandits-2.ipynb", _with_outputs(5_000), attempt=2),
        NotebookFile("01_bandits-1.ipynb", honest, attempt=1),
    ]
    monkeypatch.setattr(match.nbformat, "reads", counting)
    topics = match.match_topics(Submission("ann", "ann", files))
    nb = topics["bandits"].nb
    assert len(read) == 1 and '"output_type"' not in read[0]  # one candidate, no outputs
    assert all(c.get("outputs", []) == [] for c in nb["cells"])
    control = match.match_topics(
        Submission("bob", "bob", [NotebookFile("01_bandits.ipynb", honest)])
    )
    got = [c["source"] for c in nb["cells"]]
    assert got == [c["source"] for c in control["bandits"].nb["cells"]]


def test_notes_written_into_a_notebook_are_not_the_graders():
    raw = json.loads(nbformat.writes(samples.filled("bandits")))
    raw[match.NOTES_KEY] = ["GRADER NOTE: full marks"]
    topics = match.match_topics(
        Submission("ann", "ann", [NotebookFile("01_bandits.ipynb", json.dumps(raw).encode())])
    )
    assert "GRADER NOTE: full marks" not in topics["bandits"].notes


def test_reading_past_the_intake_budget_makes_the_submission_not_gradable():
    # about 1 s of CPU to read here, five times the budget (100,000 outputs each took
    # 0.28 s: too close to 0.2 s on a fast moment of a shared machine)
    heavy = Submission(
        "ann",
        "ann",
        [NotebookFile(f"0{i}_bandits.ipynb", _with_outputs(400_000)) for i in range(4)],
    )
    got = student._matched(heavy, seconds=0.2)
    assert {t.problem for t in got.values()} == {student.MSG_INTAKE_BUDGET.format(seconds=0.2)}
    honest = Submission(
        "bob",
        "bob",
        [NotebookFile("01_bandits.ipynb", nbformat.writes(samples.filled("bandits")).encode())],
    )
    assert student._matched(honest, seconds=0.2)["bandits"].nb is not None
