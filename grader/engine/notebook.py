"""One notebook through the stages: extract, run in the sandbox, judge.

:func:`grade_notebook` decides the static statuses first (a stub or a missing
function is ``not_attempted`` without running anything), runs the rest in two
workers (the public cases in one, the hidden ones in the other, and where a question
has a reproducibility gate a third, the echo: :mod:`grader.engine.shares`), judges
every case (:mod:`grader.engine.judge.score`) and says so when a failing function
calls another graded function that fails too.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping

from assignments.questions import TOPICS, Question, questions_for
from grader.engine import graded_callees, guard, profile, shares
from grader.engine.extract import MSG_LEFT_OUT, Extraction, extract
from grader.engine.intake import TopicNotebook
from grader.engine.judge.score import _static_answer, empty, judge_question
from grader.engine.judge.specs import callees, get_spec, seeds
from grader.engine.judge.specs.base import Spec, _cache_path, run_reference
from grader.engine.results import NotebookGrade, QuestionGrade
from grader.engine.sandbox import Sandbox
from grader.engine.time_limits import time_limit

MSG_STUB = "not attempted: {name} still raises NotImplementedError (or has no body)"
MSG_MISSING_FN = "not attempted: the notebook defines no function named {name!r}.{suggest}"
MSG_ANSWER_NONE = "not attempted: {name} is still None"
MSG_ANSWER_MISSING = "not attempted: the notebook has no line {name} = ..."
MSG_CALLS = "; it calls {callee}, which lost points too: fix that one first"
MSG_CALLS_ELSEWHERE = (
    "; it calls {callee} (graded in {notebook}), which lost points there: fix that one first"
)
NOTE_BORROWED = (
    "{name} is not defined here (or still a stub): your {name} from {file} (cell {cell}) "
    "was used, as the notebook asks you to paste it"
)
MSG_NOT_GRADED_CALLEE = (
    "; it calls your {callee} of this notebook, which is not the one graded in "
    "{notebook}: its mistakes count here (paste the graded one, or fix both)"
)
MSG_NEEDS_FAILED = "; it needs cell {cell}, line {lineno}, which raised {type}: {message}"
#: the grader's own CPU seconds for judging one question's results (the reference's
#: take at most about 2: ``grader/README.md``, "The grader's budget")
JUDGE_SECONDS = float(os.environ.get("RLGRADER_JUDGE_CPU_SECONDS", "15"))
MSG_JUDGE_BUDGET = (
    "error: judging what this question's cases returned took the grader more than "
    "{seconds:g} s of CPU time (the reference's take about 1 s): return values of "
    "the size and kind the question asks for"
)


#: cells of statements lent by an earlier notebook are numbered from here (the worker
#: reports plain int cells), ``BORROWED_CELLS * (k + 1) + cell`` for the k-th topic
BORROWED_CELLS = 10_000


def _cell_text(cell: object) -> str:
    if isinstance(cell, int) and cell >= BORROWED_CELLS:
        from assignments.questions import NOTEBOOKS

        topic = TOPICS[cell // BORROWED_CELLS - 1]
        return f"{cell % BORROWED_CELLS} of {NOTEBOOKS[topic]}"
    return str(cell)


def _notes_of_run(notes: list[dict]) -> list[str]:
    out = []
    for n in notes:
        if not isinstance(n, dict):
            continue
        if n.get("cell") is None:
            continue
        where = f"cell {_cell_text(n.get('cell'))}, line {n.get('lineno')}"
        out.append(
            f"{where}: {n.get('type')}: {str(n.get('message', ''))[:300]} (this "
            "statement was skipped; what depends on it will fail)"
        )
    return out


def borrow(
    ext: Extraction, topic: str, others: Mapping[str, TopicNotebook] | None
) -> tuple[list[dict], list[str]]:
    """The statements of functions from earlier notebooks that this one calls but does
    not define (or left a stub), taken from where the student wrote them, and a note
    for each: a forgotten paste costs nothing."""
    if not others:
        return [], []
    earlier = TOPICS[: TOPICS.index(topic)]
    statements: list[dict] = []
    notes: list[str] = []
    for other in earlier:
        tnb = others.get(other)
        if tnb is None or tnb.nb is None:
            continue
        for q in questions_for(other):
            info = ext.functions.get(q.name)
            wanted = q.kind == "function" and q.name in ext.reads
            if not wanted or (info is not None and not info.is_stub):
                continue
            theirs = extract(tnb.nb, [q.name])
            found = theirs.functions.get(q.name)
            if found is None or found.is_stub:
                continue
            for i in theirs.needs.get(q.name, []):
                st = dict(theirs.statements[i])
                st["cell"] = BORROWED_CELLS * (TOPICS.index(other) + 1) + st["cell"]
                statements.append({k: st[k] for k in ("cell", "lineno", "source", "names")})
            notes.append(NOTE_BORROWED.format(name=q.name, file=tnb.file, cell=found.cell))
    return statements, notes


def grade_notebook(
    tnb: TopicNotebook,
    qids: list[str] | None,
    sandbox: Sandbox | None,
    others: Mapping[str, TopicNotebook] | None = None,
    earlier: Mapping[str, QuestionGrade] | None = None,
) -> NotebookGrade:
    """Grade the questions ``qids`` (default: all) of one topic's notebook; ``others``
    (topic -> notebook) lend the functions of earlier notebooks it calls, ``earlier``
    (question id -> grade) are the grades of those notebooks, to name a failing callee."""
    questions = [q for q in questions_for(tnb.topic) if qids is None or q.id in qids]
    grades: dict[str, QuestionGrade] = {}
    if tnb.nb is None:
        for q in questions:
            grades[q.id] = empty(q, "not_gradable", tnb.problem or "not gradable")
        return NotebookGrade(tnb.topic, tnb.file, grades, list(tnb.notes))
    with profile.stage("extraction"):
        ext: Extraction = extract(tnb.nb, [q.name for q in questions_for(tnb.topic)])
    to_run: list[Question] = []
    for q in questions:
        if q.kind == "function":
            info = ext.functions.get(q.name)
            if info is None:
                grades[q.id] = empty(
                    q,
                    "not_attempted",
                    MSG_MISSING_FN.format(name=q.name, suggest=ext.suggest(q.name)),
                )
            elif info.is_stub:
                grades[q.id] = empty(q, "not_attempted", MSG_STUB.format(name=q.name))
            else:
                to_run.append(q)
        else:
            ans = ext.answers.get(q.name)
            if ans is None:
                grades[q.id] = empty(q, "not_attempted", MSG_ANSWER_MISSING.format(name=q.name))
            elif ans.static and ans.value is None:
                grades[q.id] = empty(q, "not_attempted", MSG_ANSWER_NONE.format(name=q.name))
            elif ans.static:
                grades[q.id] = _static_answer(q, ans.value)
            else:
                to_run.append(q)
    notes = list(tnb.notes) + list(ext.notes)
    foreign: set[str] = set()
    if to_run:
        if sandbox is None:
            raise ValueError("a sandbox is needed to run student code")
        lent, lent_notes = borrow(ext, tnb.topic, others)
        notes += lent_notes
        replaced = {n for st in lent for n in st["names"]}
        statements = lent + [
            {k: st[k] for k in ("cell", "lineno", "source", "names")}
            for st in ext.statements
            if not (replaced & set(st["names"]) and _is_stub_statement(ext, st))
        ]
        offset = seeds.offset_for(json.dumps(statements, sort_keys=True, default=str))
        public, hidden, where, plans = _shares(to_run, offset, watched=False)
        echo = []
        for q in to_run:
            pool = _seed_dependent(get_spec(q.id)) if where[q.id].gates else []
            e_plan = shares.echo(plans[q.id], where[q.id], offset, pool)
            if e_plan is not None:
                echo.append(e_plan)
        limits = {q.id: time_limit(q) for q in to_run}
        p_run, h_run, e_run = sandbox.run_apart(statements, public, hidden, limits, echo=echo)
        foreign = graded_callees.not_graded_here(ext, tnb.topic, others)
        notes += _notes_of_run(p_run.notes)  # the hidden worker's notes are never shown
        failed = _failed_statements(ext, p_run.notes)
        for q in to_run:
            grades[q.id] = _judged(q, where[q.id], p_run, h_run, e_run, limits[q.id], foreign)
        again = [q for q in to_run if _run_again_watched(q, grades[q.id])]
        if again:  # the callers that lost points, with their graded callees watched
            public, hidden, where2, _ = _shares(again, offset, watched=True)
            p2, h2 = sandbox.run_apart(statements, public, hidden, limits)
            for q in again:  # (the echo's values of the first run: compared as before)
                grades[q.id] = _judged(q, where2[q.id], p2, h2, e_run, limits[q.id], foreign)
        for q in to_run:
            callees.name_callees(q.id, grades[q.id])
            _explain_not_graded(ext, q, grades[q.id], foreign)
            _explain_failed_statement(ext, q, grades[q.id], failed)
    _explain_knock_on(ext, questions, grades, earlier or {}, foreign)
    explain_left_out(ext, grades.values())
    ordered = {q.id: grades[q.id] for q in questions}
    if all(g.status == "passed" for g in ordered.values()):
        notes = list(tnb.notes)  # what the grader did explains no lost point: say nothing
    return NotebookGrade(tnb.topic, tnb.file, ordered, notes)


def _explain_not_graded(ext: Extraction, q: Question, g: QuestionGrade, foreign: set) -> None:
    from assignments.questions import NOTEBOOKS, QUESTIONS

    info = ext.functions.get(q.name)
    if g.status == "passed" or info is None:
        return
    for other in QUESTIONS:
        if other.name in foreign and other.name in info.calls:
            g.message += MSG_NOT_GRADED_CALLEE.format(
                callee=other.name, notebook=NOTEBOOKS[other.topic]
            )
            return


def _shares(questions: list[Question], offset: int, watched: bool) -> tuple:
    """``(public, hidden, where, plans)``: the plans of ``questions`` for the public and
    the hidden worker, where each case went (:func:`shares.split`), and each question's
    whole plan (question id -> plan), its callees watched only when ``watched``."""
    public, hidden, where, plans = [], [], {}, {}
    for q in questions:
        cases = get_spec(q.id).cases()
        plans[q.id] = _question_plan(q, cases, watched)
        p_plan, h_plan, where[q.id] = shares.split(plans[q.id], cases, offset)
        public.append(p_plan)
        if h_plan is not None:
            hidden.append(h_plan)
    return public, hidden, where, plans


def _judged(q: Question, where, p_run, h_run, e_run, limit: float, foreign: set) -> QuestionGrade:
    """``q`` judged on what its public, hidden and echo workers sent back."""
    run = shares.merge(
        q.id,
        where,
        p_run.questions.get(q.id),
        h_run.questions.get(q.id),
        limit,
        e_run.questions.get(q.id),
    )
    with profile.stage("judging", q.id), callees.not_graded_here(foreign):
        return judge_within_budget(q, run)


def _question_plan(q: Question, cases: list, watched: bool) -> dict:
    """What the workers get for ``q``: its cases' plans, each asking the worker to record
    the graded callees it calls (:data:`callees.WATCH`) only when ``watched``."""
    plans = [c.plan if watched else _unwatched(c.plan) for c in cases]
    return {"qid": q.id, "kind": q.kind, "name": q.name, "cases": plans}


def _unwatched(plan: dict) -> dict:
    return {k: v for k, v in plan.items() if k != callees.WATCH} if callees.WATCH in plan else plan


def _run_again_watched(q: Question, g: QuestionGrade) -> bool:
    """Whether ``q`` runs again with its graded callees watched: it calls one (its cases
    carry a watch), and it lost points in a way a wrong callee can cause.  Recording
    every callee call costs more than the run itself (a Q-learning run calls its update
    and epsilon_greedy every step), and a caller that earned its points never needs the
    record, so the first run records nothing; the record only ever credits a failing
    case (:mod:`.judge.specs.callees`), and a caller right for what its callee answered
    is judged on the watched run exactly as it would have been in one watched run."""
    if g.status not in ("partial", "failed", "error") or g.points >= g.max_points:
        return False
    return any(callees.WATCH in c.plan for c in get_spec(q.id).cases())


def judge_within_budget(q: Question, run, seconds: float | None = None) -> QuestionGrade:
    """:func:`judge_question` under :data:`JUDGE_SECONDS` of the grader's CPU time: what
    the student's code returned decides how long judging takes, so running out is
    their question's ``error`` with :data:`MSG_JUDGE_BUDGET`, never the grader's.
    The expected values are computed first, outside the budget (they are ours)."""
    seconds = JUDGE_SECONDS if seconds is None else seconds
    spec = get_spec(q.id)
    spec.cases()
    spec.expected()
    budget = None
    try:
        with guard.cpu_budget(seconds) as budget:
            return judge_question(q, run)
    except guard.BudgetExceeded as exc:
        if budget is None or exc.budget is not budget:
            raise  # an outer budget (the notebook's): ours
        return empty(q, "error", MSG_JUDGE_BUDGET.format(seconds=seconds))


def _seed_dependent(spec: Spec) -> list[int]:
    """The hidden cases the echo may run (:func:`.seeds.seed_dependent`), cached beside
    the question's expected values."""
    path = _cache_path(spec, 0, spec.cases())
    cache = path.with_name(path.stem + "-seeded.json") if path is not None else None
    return seeds.seed_dependent(spec, run_reference, cache)


def _is_stub_statement(ext: Extraction, st: dict) -> bool:
    info = ext.functions.get(st["names"][0]) if len(st["names"]) == 1 else None
    return (
        info is not None
        and info.is_stub
        and (info.cell, info.lineno)
        == (
            st["cell"],
            st["lineno"],
        )
    )


def _failed_statements(ext: Extraction, notes: list[dict]) -> dict[int, dict]:
    """The positions in ``ext.statements`` of the statements that raised."""
    where = {(st["cell"], st["lineno"]): i for i, st in enumerate(ext.statements)}
    out = {}
    for n in notes:
        if isinstance(n, dict) and (n.get("cell"), n.get("lineno")) in where:
            out[where[n["cell"], n["lineno"]]] = n
    return out


def _explain_failed_statement(
    ext: Extraction, q: Question, g: QuestionGrade, failed: dict[int, dict]
) -> None:
    """Say why a question could not run: a statement it needs raised."""
    if g.status in ("passed",) or not failed:
        return
    for i in ext.needs.get(q.name, []):
        if i in failed:
            n = failed[i]
            g.message += MSG_NEEDS_FAILED.format(
                cell=n["cell"],
                lineno=n["lineno"],
                type=n.get("type", "an exception"),
                message=str(n.get("message", ""))[:120],
            )
            return


_UNDEFINED = re.compile(r"name '([A-Za-z_][A-Za-z0-9_]*)' is not defined")


def explain_left_out(ext: Extraction, grades) -> None:
    """Name the left-out statement that binds a name a question failed on (a NameError
    in one of its cases), with its cell and line; nothing when no question needs it."""
    binder = {}
    for lo in ext.left_out:
        for name in lo.names:
            binder.setdefault(name, lo)
    if not binder:
        return
    for g in grades:
        if g.status == "passed":
            continue
        texts = [g.message] + [t for c in g.cases for t in (c.message, c.detail)]
        names = [m.group(1) for t in texts for m in _UNDEFINED.finditer(t or "")]
        for name in dict.fromkeys(names):
            if name in binder:
                lo = binder[name]
                g.message += MSG_LEFT_OUT.format(
                    name=name, code=lo.code, cell=lo.cell, lineno=lo.lineno
                )
                break


def _explain_knock_on(
    ext: Extraction,
    questions: list[Question],
    grades: dict[str, QuestionGrade],
    earlier: Mapping[str, QuestionGrade],
    foreign: set[str] = frozenset(),
) -> None:
    """Say so when a failing function calls another graded function that fails too, in
    this notebook or in an earlier one (named; not when the one that ran here is not
    the graded one: :data:`MSG_NOT_GRADED_CALLEE` says so)."""
    from assignments.questions import NOTEBOOKS, get_question

    lost = ("partial", "failed", "error", "not_attempted", "timeout")
    by_name = {}
    for qid, other in earlier.items():
        q = get_question(qid)
        if q.kind == "function" and other.status in lost and q.name not in foreign:
            by_name[q.name] = MSG_CALLS_ELSEWHERE.format(callee=q.name, notebook=NOTEBOOKS[q.topic])
    for q in questions:
        if q.kind == "function" and grades[q.id].status in lost:
            by_name[q.name] = MSG_CALLS.format(callee=q.name)
    for q in questions:
        g = grades[q.id]
        info = ext.functions.get(q.name)
        if info is None or g.status not in ("partial", "failed", "error"):
            continue
        for callee in sorted(info.calls):
            if callee != q.name and callee in by_name:
                g.message += by_name[callee]
                break
