"""Everything the grader writes: gradebook, per-student feedback, class summary.

* ``gradebook.csv``: ``student, total, max_total`` and the points of every question;
* ``gradebook.json``: ``{"grader": {...}, "questions": {qid: {"max_points"}},
  "students": {student: {"total", "max_total", "questions": {qid: {"points",
  "max_points", "status", "message", "cases": [...]}}, "notes"}}}``;
* ``<student>/feedback.md`` and ``feedback.html`` (self-contained: plots are
  embedded, so it reads offline), plots under ``<student>/plots/``;
* ``summary.txt`` and ``summary.png``: score distribution, pass rate per question.

Every file is written with :func:`write_atomic`; nothing in these files depends
on timing, so the same submissions give byte-identical gradebooks.
"""

from __future__ import annotations

import base64
import contextlib
import csv
import html
import io
import json
import os
import statistics
import tempfile
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, Any

from assignments.questions import get_question

if TYPE_CHECKING:  # pragma: no cover
    from grader.grade import CaseGrade, QuestionGrade
    from grader.pipeline import Gradebook, StudentGrade

TMP_PREFIX = ".tmp-"
STATUS_TEXT = {
    "passed": "passed",
    "partial": "partly correct",
    "failed": "failed",
    "not_attempted": "not attempted",
    "error": "error",
    "timeout": "timed out",
    "not_gradable": "not gradable",
}


# ------------------------------------------------------------------------ files
def write_atomic(path: Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` so that no reader ever sees a partial file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(prefix=TMP_PREFIX + path.name + ".", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def remove_stale_temporaries(out: Path) -> None:
    """Temporary files an interrupted run left behind."""
    for p in Path(out).rglob(TMP_PREFIX + "*"):
        with contextlib.suppress(OSError):
            p.unlink()


def num(x: float) -> str:
    """A number as the gradebook prints it: ``2``, ``1.5``, ``0.6667``."""
    text = f"{x:.4f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


# ------------------------------------------------------------------------ plots
def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None}, bbox_inches="tight")
    return buf.getvalue()


def plot_case(plot: dict[str, Any]) -> bytes | None:
    """A student's curve against the reference band (only the testbed for now)."""
    if plot.get("kind") != "testbed":
        return None
    import numpy as np

    got = [np.asarray(c, dtype=float) for c in plot["got"]]
    mean = np.asarray(plot["mean"], dtype=float)
    sd = np.asarray(plot["sd"], dtype=float)
    fig = _figure(9, 3.2)
    titles = ("average reward", "% optimal action")
    for i, ax in enumerate(fig.subplots(1, 2)):
        steps = np.arange(1, got[i].size + 1)
        scale = 100 if i else 1
        ax.fill_between(
            steps,
            scale * (mean[i] - 2 * sd[i]),
            scale * (mean[i] + 2 * sd[i]),
            color="0.8",
            label="reference (mean ± 2 sd)",
        )
        ax.plot(steps, scale * mean[i], color="0.4", lw=1)
        ax.plot(steps, scale * got[i], color="C3", lw=1, label="your run_testbed")
        ax.set_xlabel("step")
        ax.set_title(f"{titles[i]}, epsilon = {plot['epsilon']}")
    fig.axes[0].legend(loc="lower right", fontsize=8)
    return _png(fig)


def summary_png(book: Gradebook) -> bytes:
    import numpy as np

    qids = book.qids
    fig = _figure(10, 3 + 0.22 * len(qids))
    grid = fig.add_gridspec(2, 1, height_ratios=[1, max(1.5, 0.12 * len(qids))])
    ax = fig.add_subplot(grid[0])
    totals = [s.total for s in book.students]
    top = max((s.max_total for s in book.students), default=1) or 1
    ax.hist(totals, bins=np.linspace(0, top, 21), color="C0", edgecolor="white")
    ax.set_title(f"total points ({len(totals)} students, max {num(top)})")
    ax.set_xlabel("points")
    ax = fig.add_subplot(grid[1])
    rates = [_pass_rate(book, q) for q in qids]
    y = np.arange(len(qids))[::-1]
    ax.barh(y, [100 * r for r in rates], color="C2")
    ax.set_yticks(y, qids, fontsize=7)
    ax.set_xlim(0, 100)
    ax.set_xlabel("% of students with full marks")
    fig.tight_layout()
    return _png(fig)


def _pass_rate(book: Gradebook, qid: str) -> float:
    n = len(book.students)
    return sum(s.questions[qid].status == "passed" for s in book.students) / n if n else 0.0


# ------------------------------------------------------------------------ feedback
def _case_lines(c: CaseGrade) -> list[str]:
    mark = "PASS" if c.passed else ("PART" if c.score > 0 else "FAIL")
    lines = [f"- **{mark}** {c.label}" + ("" if c.passed else f" -- {c.message}")]
    if c.public and not c.passed:
        if c.expected:
            lines.append(f"    - expected: `{c.expected}`")
        if c.got:
            lines.append(f"    - got: `{c.got}`")
    if len(c.parts) > 1 and not c.passed:
        for p in c.parts:
            state = "ok" if p["score"] >= 1 else "wrong"
            lines.append(
                f"    - {p['label']}: {state}" + ("" if p["score"] >= 1 else f" ({p['message']})")
            )
    if c.hint and not c.passed:
        lines.append(f"    - hint: {c.hint}")
    return lines


MSG_SEE_NOTES = "not gradable: see the note on this notebook at the top"


def _notes_and_unreadable(g: StudentGrade) -> tuple[list[str], set[str]]:
    """The notes, plus one note per notebook that could not be graded (instead of the
    same message under each of its questions)."""
    messages: list[str] = []
    for q in g.questions.values():
        if q.status == "not_gradable" and q.message not in messages:
            messages.append(q.message)
    return [*messages, *g.notes], set(messages)


def feedback_markdown(g: StudentGrade, plots: dict[tuple[str, int], str]) -> str:
    lines = [
        f"# Feedback for {g.student}",
        "",
        f"**Total: {num(g.total)} / {num(g.max_total)} points**",
        "",
        "| question | points | status |",
        "|---|---:|---|",
    ]
    for qid, q in g.questions.items():
        lines.append(
            f"| {qid} | {num(q.points)} / {num(q.max_points)} | "
            f"{STATUS_TEXT.get(q.status, q.status)} |"
        )
    notes, shown = _notes_and_unreadable(g)
    if notes:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in notes]
    for qid, q in g.questions.items():
        question = get_question(qid)
        lines += [
            "",
            f"## {qid}: {num(q.points)} / {num(q.max_points)} "
            f"({STATUS_TEXT.get(q.status, q.status)})",
            "",
            f"_{question.summary}_",
            "",
            MSG_SEE_NOTES if q.message in shown else q.message,
        ]
        if question.kind == "function":
            lines.append(f"(time limit {question.time_limit:g} s)")
        if q.cases:
            lines.append("")
        for i, c in enumerate(q.cases):
            lines += _case_lines(c)
            if (qid, i) in plots:
                lines += ["", f"![{qid} case {i + 1}]({plots[(qid, i)]})", ""]
        if q.output and q.status != "passed":
            lines += [
                "",
                "Your code printed (first lines):",
                "",
                "```",
                q.output[:1500].replace("```", "'''"),
                "```",
            ]
    return "\n".join(lines) + "\n"


_CSS = """body{font-family:system-ui,sans-serif;max-width:60rem;margin:2rem auto;padding:0 1rem;
color:#222;line-height:1.45}table{border-collapse:collapse}td,th{border:1px solid #ccc;
padding:.2rem .6rem}td.n{text-align:right}.passed{color:#176c2f}.partial{color:#8a6100}
.failed,.error,.timeout,.not_gradable{color:#a31515}.not_attempted{color:#666}
code{background:#f3f3f3;padding:0 .2rem}li{margin:.15rem 0}pre{background:#f6f6f6;
padding:.5rem;overflow:auto}img{max-width:100%}.mark{font-weight:bold}"""


def feedback_html(g: StudentGrade, images: dict[tuple[str, int], bytes]) -> str:
    e = html.escape
    out = [
        "<!DOCTYPE html>",
        "<html lang='en'><head><meta charset='utf-8'>",
        f"<title>Feedback for {e(g.student)}</title><style>{_CSS}</style></head><body>",
        f"<h1>Feedback for {e(g.student)}</h1>",
        f"<p><b>Total: {num(g.total)} / {num(g.max_total)} points</b></p>",
        "<table><tr><th>question</th><th>points</th><th>status</th></tr>",
    ]
    for qid, q in g.questions.items():
        out.append(
            f"<tr><td><a href='#{e(qid)}'>{e(qid)}</a></td><td class='n'>"
            f"{num(q.points)} / {num(q.max_points)}</td><td class='{q.status}'>"
            f"{e(STATUS_TEXT.get(q.status, q.status))}</td></tr>"
        )
    out.append("</table>")
    notes, shown = _notes_and_unreadable(g)
    if notes:
        out.append("<h2>Notes</h2><ul>" + "".join(f"<li>{e(n)}</li>" for n in notes) + "</ul>")
    for qid, q in g.questions.items():
        question = get_question(qid)
        message = MSG_SEE_NOTES if q.message in shown else q.message
        out.append(
            f"<h2 id='{e(qid)}'>{e(qid)}: {num(q.points)} / {num(q.max_points)} "
            f"<span class='{q.status}'>({e(STATUS_TEXT.get(q.status, q.status))})"
            f"</span></h2><p><i>{e(question.summary)}</i></p><p>{e(message)}</p>"
        )
        if q.cases:
            out.append("<ul>")
        for i, c in enumerate(q.cases):
            cls = "passed" if c.passed else ("partial" if c.score > 0 else "failed")
            mark = "PASS" if c.passed else ("PART" if c.score > 0 else "FAIL")
            item = f"<li><span class='mark {cls}'>{mark}</span> {e(c.label)}"
            if not c.passed:
                item += f" &mdash; {e(c.message)}"
                sub = []
                if c.public and c.expected:
                    sub.append(f"expected: <code>{e(c.expected)}</code>")
                if c.public and c.got:
                    sub.append(f"got: <code>{e(c.got)}</code>")
                if len(c.parts) > 1:
                    for p in c.parts:
                        ok_ = p["score"] >= 1
                        sub.append(
                            f"{e(p['label'])}: {'ok' if ok_ else 'wrong'}"
                            + ("" if ok_ else f" ({e(p['message'])})")
                        )
                if c.hint:
                    sub.append(f"hint: {e(c.hint)}")
                if sub:
                    item += "<ul>" + "".join(f"<li>{s}</li>" for s in sub) + "</ul>"
            if (qid, i) in images:
                data = base64.b64encode(images[(qid, i)]).decode()
                item += f"<br><img alt='plot' src='data:image/png;base64,{data}'>"
            out.append(item + "</li>")
        if q.cases:
            out.append("</ul>")
        if q.output and q.status != "passed":
            out.append(f"<p>Your code printed (first lines):</p><pre>{e(q.output[:1500])}</pre>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def write_feedback(out: Path, g: StudentGrade) -> None:
    folder = Path(out) / g.student
    images: dict[tuple[str, int], bytes] = {}
    paths: dict[tuple[str, int], str] = {}
    for qid, q in g.questions.items():
        for i, c in enumerate(q.cases):
            if c.plot:
                png = plot_case(c.plot)
                if png:
                    name = f"plots/{qid}-{i + 1}.png"
                    write_atomic(folder / name, png)
                    images[(qid, i)], paths[(qid, i)] = png, name
    write_atomic(folder / "feedback.md", feedback_markdown(g, paths))
    write_atomic(folder / "feedback.html", feedback_html(g, images))


# ------------------------------------------------------------------------ gradebook
def _case_json(c: CaseGrade) -> dict[str, Any]:
    d: dict[str, Any] = {
        "label": c.label,
        "public": c.public,
        "score": round(c.score, 4),
        "passed": c.passed,
        "message": c.message,
    }
    if c.hint:
        d["hint"] = c.hint
    if c.detail:
        d["teacher_detail"] = c.detail
    return d


def _question_json(q: QuestionGrade) -> dict[str, Any]:
    return {
        "points": q.points,
        "max_points": q.max_points,
        "status": q.status,
        "message": q.message,
        "cases": [_case_json(c) for c in q.cases],
    }


def gradebook_dict(book: Gradebook) -> dict[str, Any]:
    from grader.pipeline import GRADER_VERSION

    return {
        "grader": {"version": GRADER_VERSION, "isolation": book.isolation},
        "questions": {qid: {"max_points": float(get_question(qid).points)} for qid in book.qids},
        "students": {
            s.student: {
                "total": s.total,
                "max_total": s.max_total,
                "notes": s.notes,
                "notebooks": s.notebooks,
                "questions": {qid: _question_json(s.questions[qid]) for qid in book.qids},
            }
            for s in book.students
        },
    }


def gradebook_csv(book: Gradebook) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["student", "total", "max_total", *book.qids])
    for s in book.students:
        w.writerow(
            [
                s.student,
                num(s.total),
                num(s.max_total),
                *(num(s.questions[q].points) for q in book.qids),
            ]
        )
    return buf.getvalue()


def summary_text(book: Gradebook) -> str:
    totals = [s.total for s in book.students]
    top = max((s.max_total for s in book.students), default=0)
    lines = [
        f"{len(totals)} students, {len(book.qids)} questions, {num(top)} points",
        f"total: mean {num(statistics.fmean(totals)) if totals else '-'}, median "
        f"{num(statistics.median(totals)) if totals else '-'}, min "
        f"{num(min(totals)) if totals else '-'}, max {num(max(totals)) if totals else '-'}",
        "",
        f"{'question':<44} {'full marks':>10} {'mean':>7}  statuses",
    ]
    for qid in book.qids:
        qs = [s.questions[qid] for s in book.students]
        counts = Counter(q.status for q in qs)
        mean = statistics.fmean(q.points for q in qs) if qs else 0.0
        status = ", ".join(f"{k} {counts[k]}" for k in sorted(counts))
        lines.append(f"{qid:<44} {100 * _pass_rate(book, qid):>9.0f}% {num(mean):>7}  {status}")
    return "\n".join(lines) + "\n"


def write_gradebook(book: Gradebook) -> None:
    out = Path(book.out)
    write_atomic(out / "gradebook.csv", gradebook_csv(book))
    write_atomic(
        out / "gradebook.json",
        json.dumps(gradebook_dict(book), indent=1, ensure_ascii=False) + "\n",
    )
    write_atomic(out / "summary.txt", summary_text(book))
    write_atomic(out / "summary.png", summary_png(book))


def print_gradebook(book: Gradebook, file=None) -> None:
    """The gradebook as a table on the terminal (topic subtotals, then the total)."""
    import sys

    from assignments.questions import TOPICS

    f = file or sys.stdout
    topics = [t for t in TOPICS if any(q.startswith(t + ".") for q in book.qids)]
    head = f"{'student':<20}" + "".join(f"{t[:12]:>13}" for t in topics) + f"{'total':>10}"
    f.write(head + "\n" + "-" * len(head) + "\n")
    for s in book.students:
        row = f"{s.student[:20]:<20}"
        for t in topics:
            qs = [s.questions[q] for q in book.qids if q.startswith(t + ".")]
            row += (
                f"{num(sum(q.points for q in qs)) + '/' + num(sum(q.max_points for q in qs)):>13}"
            )
        f.write(row + f"{num(s.total):>10}\n")
