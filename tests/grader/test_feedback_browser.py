"""The feedback pages and the class summary in a real browser (headless Chromium).

A class with every status (``fixtures/every_status.py``) is written by the report,
then each student's ``feedback.html`` and ``summary.html`` are opened in Chromium
(the system's ``chromium``, installed by ``.ci/browser-setup``; driven by
Playwright).  Each page must show every question, every subtotal and every figure
(the images decoded), raise no console error, keep one ``lang``, headings in order,
an ``alt`` on every image and a sign beside every status colour; at a phone's width
nothing may run off the page, and printed, the folded questions are there.
Screenshots are kept in ``out/browser/`` for a person to look at.  Without Chromium
or Playwright the tests are skipped, saying why.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import pytest
from fixtures.every_status import every_status_class

from grader.engine.report.classview import STATUS_STYLE
from grader.engine.report.feedback import write_feedback
from grader.engine.report.gradebook import book_topics, subtotals, write_gradebook
from grader.engine.report.model import STATUS_SIGN, num

CHROMIUM = os.environ.get("RLGRADER_CHROMIUM", "/usr/bin/chromium")
SHOTS = Path(__file__).resolve().parents[2] / "out" / "browser"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
PHONE = {"width": 375, "height": 740}


def _why_not() -> str | None:
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed (pip install -e '.[dev]')"
    if not Path(CHROMIUM).is_file():
        return f"no Chromium at {CHROMIUM} (bash .ci/browser-setup installs Debian's chromium)"
    return None


@pytest.fixture(scope="module")
def browser():
    why = _why_not()
    if why:
        print(f"browser tests skipped: {why}")
        pytest.skip(why)
    from playwright.sync_api import sync_playwright

    profile = tempfile.mkdtemp(prefix="rlgrader-chromium-")
    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, args=ARGS, headless=True
        )
        try:
            yield context
        finally:
            context.close()
            shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    out = tmp_path_factory.mktemp("every-status")
    book = every_status_class(out)
    for g in book.students:
        write_feedback(out, g)
    write_gradebook(book)
    return out, book


def _open(context, path: Path, viewport=None):
    page = context.new_page()
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    if viewport:
        page.set_viewport_size(viewport)
    page.goto(path.as_uri())
    page.wait_for_load_state("load")
    return page, errors


def _structure(page) -> dict:
    return page.evaluate(
        """() => ({
        langs: document.querySelectorAll('[lang]').length,
        lang: document.documentElement.lang,
        headings: [...document.querySelectorAll('h1,h2,h3,h4,h5,h6')].map(h => +h.tagName[1]),
        images: [...document.images].map(i => ({alt: i.getAttribute('alt') || '',
                                                ok: i.complete && i.naturalWidth > 0})),
        text: document.body.innerText,
        overflow: document.documentElement.scrollWidth - window.innerWidth,
    })"""
    )


def _valid(s: dict) -> None:
    assert s["langs"] == 1 and s["lang"] == "en"
    levels = s["headings"]
    assert levels[0] == 1 and levels.count(1) == 1
    assert all(b <= a + 1 for a, b in zip(levels, levels[1:], strict=False)), levels
    assert all(i["alt"].strip() and i["ok"] for i in s["images"]), s["images"]


def _shot(page, name: str) -> None:
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / name), full_page=True)


def test_every_students_feedback_shows_every_question_subtotal_and_figure(browser, pages):
    out, book = pages
    for g in book.students:
        page, errors = _open(browser, out / "students" / g.student / "feedback.html")
        page.evaluate("() => document.querySelectorAll('details').forEach(d => d.open = true)")
        s = _structure(page)
        _valid(s)
        for qid in book.qids:
            assert qid in s["text"], (g.student, qid)
        for topic, points in subtotals(book, g).items():
            top = sum(g.questions[q].max_points for q in book.qids if q.startswith(topic + "."))
            assert f"{num(points)} / {num(top)} points" in s["text"], (g.student, topic)
        lost = [q for q in book.qids if g.questions[q].points < g.questions[q].max_points]
        plots = out / "students" / g.student / "plots"
        drawn = sorted(p.stem for p in plots.iterdir()) if plots.is_dir() else []
        assert len(s["images"]) == len(drawn) and set(drawn) <= set(lost)
        for status in {g.questions[q].status for q in book.qids}:  # colour is not alone
            assert STATUS_SIGN[status] in s["text"], (g.student, status)
        assert errors == [], errors
        _shot(page, f"feedback-{g.student}.png")
        page.close()
    ada = {p.stem for p in (out / "students" / "ada" / "plots").iterdir()}
    # every learning question ada lost points on has its figure (the testbed's too)
    assert ada == {q for q in book.qids if q in _figure_questions()}


def _figure_questions() -> set[str]:
    from grader.engine.judge.figures import FIGURES

    return {*FIGURES, "bandits.run_testbed"}


def test_the_class_summary_shows_the_heatmap_and_the_reasons(browser, pages):
    out, book = pages
    page, errors = _open(browser, out / "summary.html")
    s = _structure(page)
    _valid(s)
    assert len(s["images"]) == 1  # summary.png: the heatmap and the totals
    cells = page.eval_on_selector_all("table.grid td[title]", "tds => tds.map(t => t.title)")
    assert len(cells) == len(book.students) * len(book.qids)
    for status, (_colour, letter) in STATUS_STYLE.items():  # every status, by letter too
        assert any(c.split(": ", 1)[1].startswith(_text(status)) for c in cells), status
        assert f"{letter}" in s["text"]
    assert "timed out" in s["text"] and "ben" in s["text"]
    assert errors == [], errors
    _shot(page, "summary.png")
    page.close()


def _text(status: str) -> str:
    from grader.engine.report.model import STATUS_TEXT

    return STATUS_TEXT[status]


def test_pages_fit_a_phone_and_print_the_folded_questions(browser, pages):
    out, _book = pages
    for name in ("students/ada/feedback.html", "students/ben/feedback.html", "summary.html"):
        page, errors = _open(browser, out / name, viewport=PHONE)
        s = _structure(page)
        # the wide tables scroll inside their own box; the page itself does not
        assert s["overflow"] <= 1, (name, s["overflow"])
        assert errors == []
        if name == "students/ada/feedback.html":
            _shot(page, "feedback-ada-phone.png")
            hidden = page.evaluate("() => document.querySelector('details li').checkVisibility()")
            page.emulate_media(media="print")
            shown = page.evaluate("() => document.querySelector('details li').checkVisibility()")
            assert hidden is False and shown is True  # folded on screen, printed on paper
            assert page.pdf()[:4] == b"%PDF"
        page.close()


def test_book_topics_are_the_sections(pages):
    # control for the browser tests' expectations: the subtotals they look for exist
    _out, book = pages
    assert book_topics(book) == list(dict.fromkeys(q.split(".")[0] for q in book.qids))


def test_a_graded_class_reads_the_same(browser, reference_class):
    """The pages of a class graded for real (the session's reference, stubs and
    correct-but-different students) hold the same structure and raise no error."""
    _subs, out, book = reference_class
    for sid in book["students"]:
        page, errors = _open(browser, out / "students" / sid / "feedback.html")
        page.evaluate("() => document.querySelectorAll('details').forEach(d => d.open = true)")
        s = _structure(page)
        _valid(s)
        assert all(q in s["text"] for q in book["questions"]) and errors == []
        page.close()
    page, errors = _open(browser, out / "summary.html")
    _valid(_structure(page))
    assert errors == []
    _shot(page, "summary-graded.png")
    page.close()
