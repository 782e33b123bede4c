"""The templates that lay out the report model: Markdown, HTML and plain text.

Two Jinja environments over ``templates/``: the HTML one escapes every value
(autoescape), the Markdown and text one does not.  Templates only lay out what
:mod:`.model` built; they decide nothing.
"""

from __future__ import annotations

import base64
from functools import cache
from pathlib import Path

import jinja2
from markupsafe import Markup

from grader.engine.report.model import (
    MSG_NOT_GRADED_HEAD,
    MSG_NOTES_HEAD,
    MSG_PRINTED,
    CaseView,
    ClassSummary,
    Feedback,
)

TEMPLATES = Path(__file__).with_name("templates")


@cache
def _env(html: bool) -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES),
        autoescape=html,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        undefined=jinja2.StrictUndefined,
    )


@cache
def _css() -> Markup:
    return Markup((TEMPLATES / "feedback.css").read_text(encoding="utf-8").rstrip("\n"))


def feedback_markdown(fb: Feedback, plots: dict[str, str]) -> str:
    """``feedback.md``; ``plots`` maps a question's figure key to the image's relative path."""
    return (
        _env(False).get_template("feedback.md.j2").render(fb=fb, plots=plots, printed=MSG_PRINTED)
    )


def feedback_html(fb: Feedback, images: dict[str, bytes]) -> str:
    """``feedback.html``, self-contained: the plots are embedded as base64 PNG."""
    encoded = {k: base64.b64encode(v).decode() for k, v in images.items()}
    return (
        _env(True)
        .get_template("feedback.html.j2")
        .render(fb=fb, images=encoded, css=_css(), printed=MSG_PRINTED)
    )


def case_lines_markdown(cases: list[CaseView]) -> str:
    """The Markdown lines of some cases (the same macro as ``feedback.md``)."""
    macro = _env(False).get_template("_cases.md.j2").module.case_lines
    return "".join(str(macro(c)) for c in cases)


def render_summary(summary: ClassSummary) -> str:
    """``summary.txt``."""
    return (
        _env(False)
        .get_template("summary.txt.j2")
        .render(s=summary, problems_head=MSG_NOT_GRADED_HEAD, notes_head=MSG_NOTES_HEAD)
    )
