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
from grader.engine.report.model import (
    MSG_NOT_GRADED_HEAD,
    MSG_NOTES_HEAD,
    MSG_PRINTED,
    CaseView,
    ClassSummary,
    Feedback,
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


@cache
def _css() -> Markup:
    return Markup((TEMPLATES / "feedback.css").read_text(encoding="utf-8").rstrip("\n"))


def feedback_markdown(fb: Feedback, plots: dict[str, str]) -> str:
    """``feedback.md``; ``plots`` maps a question's figure key to the image's relative path."""
    return _env("md").get_template("feedback.md.j2").render(fb=fb, plots=plots, printed=MSG_PRINTED)


def feedback_html(fb: Feedback, images: dict[str, bytes]) -> str:
    """``feedback.html``, self-contained: the plots are embedded as base64 PNG."""
    encoded = {k: base64.b64encode(v).decode() for k, v in images.items()}
    return (
        _env("html")
        .get_template("feedback.html.j2")
        .render(fb=fb, images=encoded, css=_css(), printed=MSG_PRINTED)
    )


def case_lines_markdown(cases: list[CaseView]) -> str:
    """The Markdown lines of some cases (the same macro as ``feedback.md``)."""
    macro = _env("md").get_template("_cases.md.j2").module.case_lines
    return "".join(str(macro(c)) for c in cases)


def render_summary(summary: ClassSummary) -> str:
    """``summary.txt``."""
    return (
        _env("text")
        .get_template("summary.txt.j2")
        .render(s=summary, problems_head=MSG_NOT_GRADED_HEAD, notes_head=MSG_NOTES_HEAD)
    )
