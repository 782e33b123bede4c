"""The templates that lay out the report model: Markdown, HTML and plain text.

Three Jinja environments over ``templates/``, each escaping every value it prints
for its own output (:mod:`.text`): the HTML one by its engine (autoescape, control
characters removed first), the Markdown one so that no value starts a block, opens
HTML or closes a code span or fence (``code`` and ``fence`` are its filters), the
plain-text one (``summary.txt``) to one line without control characters.  Templates
only lay out what :mod:`.model` built; they decide nothing.
"""

from __future__ import annotations

import base64
from functools import cache
from pathlib import Path

import jinja2
from markupsafe import Markup

from grader.engine.report import text
from grader.engine.report.classview import ClassPicture
from grader.engine.report.model import (
    MSG_ALL_PASSED,
    MSG_NOT_GRADED_HEAD,
    MSG_NOTES_HEAD,
    MSG_PRINTED,
    CaseView,
    ClassSummary,
    Feedback,
    QuestionView,
)

TEMPLATES = Path(__file__).with_name("templates")


#: each output's escaping of every printed value
FINALIZE = {"html": text.html_text, "md": text.md_inline, "text": text.plain}


@cache
def _env(kind: str) -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES),
        autoescape=kind == "html",
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        undefined=jinja2.StrictUndefined,
        finalize=FINALIZE[kind],
    )
    # ``laid_out``: a macro's Markdown, whose values its own expressions escaped already
    env.filters.update(code=text.md_code, fence=text.md_block, laid_out=text.Safe)
    return env


#: the templates one student's feedback is drawn with, by the escaping they are read with
FEEDBACK_TEMPLATES = {
    "md": ("feedback.md.j2", "_cases.md.j2", "gradescope.md.j2"),
    "html": ("feedback.html.j2",),
    "text": ("comment.txt.j2",),
}


def warm() -> None:
    """Compile the feedback's templates now (about 0.3 s of CPU): a process pool forked
    after this inherits them, instead of every pool process compiling its own."""
    for kind, names in FEEDBACK_TEMPLATES.items():
        for name in names:
            _env(kind).get_template(name)
    _css()


@cache
def _css() -> Markup:
    return Markup((TEMPLATES / "feedback.css").read_text(encoding="utf-8").rstrip("\n"))


def feedback_markdown(fb: Feedback, plots: dict[str, str]) -> str:
    """``feedback.md``; ``plots`` maps a question's figure key to the image's relative path."""
    return (
        _env("md")
        .get_template("feedback.md.j2")
        .render(fb=fb, plots=plots, printed=MSG_PRINTED, all_passed=MSG_ALL_PASSED)
    )


def feedback_html(fb: Feedback, images: dict[str, bytes]) -> str:
    """``feedback.html``, self-contained: the plots are embedded as base64 PNG."""
    encoded = {k: base64.b64encode(v).decode() for k, v in images.items()}
    return (
        _env("html")
        .get_template("feedback.html.j2")
        .render(fb=fb, images=encoded, css=_css(), printed=MSG_PRINTED, all_passed=MSG_ALL_PASSED)
    )


def case_lines_markdown(cases: list[CaseView]) -> str:
    """The Markdown lines of some cases (the same macro as ``feedback.md``)."""
    macro = _env("md").get_template("_cases.md.j2").module.case_lines
    return "".join(str(macro(c)) for c in cases)


def gradescope_overview(fb: Feedback) -> str:
    """The overall output of Gradescope's ``results.json``: what to fix first, the
    subtotals and the notes on the submission (Markdown; the total is Gradescope's)."""
    macro = _env("md").get_template("gradescope.md.j2").module.overview
    return str(macro(fb)).strip("\n")


def gradescope_test(q: QuestionView, notebook: str, notes: list[str] = ()) -> str:
    """One question's output in ``results.json`` (Markdown): its notebook and message,
    the notes that explain it, its cases (failed public ones in full)."""
    macro = _env("md").get_template("gradescope.md.j2").module.test
    return str(macro(q, notebook, list(notes))).strip("\n")


def render_summary(summary: ClassSummary, picture: ClassPicture | None = None) -> str:
    """``summary.txt``: the statuses per question, then (``picture``) what the class got
    wrong: the students x questions grid and the most common reasons per question."""
    return (
        _env("text")
        .get_template("summary.txt.j2")
        .render(
            s=summary,
            problems_head=MSG_NOT_GRADED_HEAD,
            notes_head=MSG_NOTES_HEAD,
            picture=picture,
        )
    )


def summary_html(picture: ClassPicture, summary: ClassSummary, png: bytes) -> str:
    """``summary.html``: the class picture, self-contained (``summary.png`` embedded)."""
    return (
        _env("html")
        .get_template("summary.html.j2")
        .render(p=picture, s=summary, png=base64.b64encode(png).decode(), css=_css())
    )


def lms_comment(fb: Feedback, link: str) -> str:
    """The short form of the feedback for an LMS's comment box (Moodle, Canvas): the
    total, the subtotals, what to fix first and where the full feedback is; plain
    text, within :data:`COMMENT_CHARS` for every student."""
    text = _env("text").get_template("comment.txt.j2").render(fb=fb, link=link).strip()
    if len(text) > COMMENT_CHARS:  # long reasons: the pointer to the full file is kept
        head, _, tail = text.rpartition("\n")
        text = head[: COMMENT_CHARS - len(tail) - 5].rstrip() + " ...\n" + tail
    return text[:COMMENT_CHARS]


#: the most an LMS comment may hold (Moodle and Canvas store more, but show little)
COMMENT_CHARS = 1500
