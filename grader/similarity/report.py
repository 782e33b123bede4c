"""The similarity report: ``OUT/similarity.html`` and ``OUT/similarity.csv``.

The HTML opens with what it is not (a verdict), then lists the students whose code
matches the hidden reference, then, per graded function, the clusters and the
flagged pairs side by side, the lines their shared fingerprints cover highlighted.
Every value is escaped by Jinja's autoescape (student ids and code are the
students' text).  The CSV has one row per flagged item, its cells made safe for
spreadsheets.  Nothing here reads or changes a grade.
"""

from __future__ import annotations

import io
from functools import cache
from pathlib import Path
from typing import Any

import jinja2

from grader.engine.report.classview import SIMILARITY_PAGE
from grader.engine.report.files import write_atomic
from grader.engine.report.text import CsvWriter
from grader.similarity.compare import Comparison
from grader.similarity.corpus import MSG_NO_CODE, REFERENCE
from grader.similarity.fingerprint import Fingerprints
from grader.similarity.flag import FunctionFlags
from grader.similarity.score import shared_lines

HTML_NAME = SIMILARITY_PAGE  #: the name the class summary links, one definition
CSV_NAME = "similarity.csv"
MSG_VERDICT = "A similarity is a reason to look, not a verdict."
MSG_NEVER_GRADES = "This report never changes a grade; nothing in it is sent to students."
MSG_HOW = (
    "Each graded function is compared on the code the grader kept for it (its helpers "
    "included), normalised: names, numbers, comments, layout, the order of independent "
    "statements and dead code do not count, and what the released notebook already "
    "holds is removed. A score is the share of fingerprints two versions have in common. "
    "A pair is flagged when its score is well above that function's own pairs "
    "(median + 3.5 robust deviations, and at least the floor)."
)
MSG_SUMMARY_LINK = "similarity report: {name} (a reason to look, not a verdict)"
#: where summary.html's own link to the report stands (engine/report/classview.py)
HTML_ANCHOR = '<h2 id="picture">'
HTML_LINK_TEXT = "Similarity between submissions"
MSG_FAILED = (
    "{owner}'s code could not be compared ({why}): a failure of ours, not theirs; "
    "their grade is untouched"
)
CSV_HEADER = ["question", "kind", "student", "other", "score", "threshold", "cluster"]
#: pairs shown side by side per function (all of them are in the CSV)
MAX_SHOWN = 10

TEMPLATES = Path(__file__).with_name("templates")


@cache
def _env() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES),
        autoescape=True,
        trim_blocks=True,
        lstrip_blocks=True,
        undefined=jinja2.StrictUndefined,
    )


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{x:.0%}"


def _side(owner: str, source: str, hits: set[int]) -> dict[str, Any]:
    lines = source.split("\n")
    while lines and not lines[-1].strip():
        lines.pop()
    return {
        "owner": owner,
        "lines": [{"no": i, "text": t, "hit": i in hits} for i, t in enumerate(lines, start=1)],
    }


def _pair_view(a_owner, a_src, a_fp: Fingerprints, b_owner, b_src, b_fp, common) -> list[dict]:
    hits_a, hits_b = shared_lines(a_fp, b_fp, common)
    return [_side(a_owner, a_src, hits_a), _side(b_owner, b_src, hits_b)]


def _function_view(ff: FunctionFlags) -> dict[str, Any]:
    fs = ff.scores
    codes = fs.codes
    member = {i: n for n, c in enumerate(ff.clusters) for i in c}
    # a pair outside every cluster first: a cluster's members are named in its line
    ordered = sorted(ff.pairs, key=lambda p: (p[0] in member, -p[2]))
    pairs = [
        {
            "score": _pct(s),
            "sides": _pair_view(
                codes[i].owner,
                codes[i].source,
                fs.prints[i],
                codes[j].owner,
                codes[j].source,
                fs.prints[j],
                fs.common,
            ),
        }
        for i, j, s in ordered[:MAX_SHOWN]
    ]
    t = ff.pair_threshold
    return {
        "qid": ff.qid,
        "compared": len(codes),
        "short": len(fs.short),
        "stubs": fs.stubs,
        "median": _pct(t.median),
        "mad": _pct(t.mad),
        "threshold": _pct(t.value),
        "note": t.note,
        "pairs": pairs,
        "hidden": max(0, len(ff.pairs) - MAX_SHOWN),
        "clusters": [[codes[i].owner for i in c] for c in ff.clusters],
        "failed": [MSG_FAILED.format(owner=c.owner, why=why) for c, why in fs.failed],
        "reference": len(ff.reference),
    }


def _reference_views(cmp: Comparison) -> list[dict[str, Any]]:
    """Per student (the most matches first), the functions matching the reference."""
    by_owner: dict[str, list[dict[str, Any]]] = {}
    for ff in cmp.functions:
        fs = ff.scores
        for i, s in ff.reference:
            ref = fs.reference
            sides = _pair_view(
                fs.codes[i].owner,
                fs.codes[i].source,
                fs.prints[i],
                REFERENCE,
                ref.source if ref else "",
                fs.reference_print or Fingerprints(),
                fs.common,
            )
            by_owner.setdefault(fs.codes[i].owner, []).append(
                {
                    "qid": ff.qid,
                    "score": _pct(s),
                    "threshold": _pct(ff.reference_threshold.value),
                    "sides": sides,
                }
            )
    order = sorted(by_owner, key=lambda o: (-len(by_owner[o]), o))
    return [{"owner": o, "matches": by_owner[o]} for o in order]


def render_html(cmp: Comparison) -> str:
    missing = [
        MSG_NO_CODE.format(n=len(names), out=out, names=", ".join(names[:20]))
        for out, names in cmp.missing.items()
    ]
    return (
        _env()
        .get_template("similarity.html.j2")
        .render(
            verdict=MSG_VERDICT,
            never_grades=MSG_NEVER_GRADES,
            how=MSG_HOW,
            missing=missing,
            cohorts=cmp.cohorts,
            reference=_reference_views(cmp),
            functions=[_function_view(ff) for ff in cmp.functions],
        )
    )


def render_csv(cmp: Comparison) -> str:
    buf = io.StringIO()
    w = CsvWriter(buf, lineterminator="\n")
    w.writerow(CSV_HEADER)
    for ff in cmp.functions:
        fs = ff.scores
        for i, s in ff.reference:
            w.writerow(
                [ff.qid, "reference", fs.codes[i].owner, REFERENCE, f"{s:.3f}",
                 f"{ff.reference_threshold.value:.3f}", ""]
            )  # fmt: skip
    for ff in cmp.functions:
        fs = ff.scores
        member = {i: n for n, c in enumerate(ff.clusters, start=1) for i in c}
        for i, j, s in ff.pairs:
            cluster = member.get(i, "")
            w.writerow(
                [ff.qid, "pair", fs.codes[i].owner, fs.codes[j].owner, f"{s:.3f}",
                 f"{ff.pair_threshold.value:.3f}", cluster]
            )  # fmt: skip
    return buf.getvalue()


def write_report(out: str | Path, cmp: Comparison) -> Path:
    """Write both files into ``out`` and link them from ``summary.txt``; the HTML's path."""
    out = Path(out)
    write_atomic(out / HTML_NAME, render_html(cmp))
    write_atomic(out / CSV_NAME, render_csv(cmp))
    _link_from_summaries(out)
    return out / HTML_NAME


def _link_from_summaries(out: Path) -> None:
    """Link the report from ``summary.txt`` and ``summary.html`` where they do not yet
    (they link it themselves when written after it: ``grade`` again)."""
    link = MSG_SUMMARY_LINK.format(name=HTML_NAME)
    text = _read(out / "summary.txt")
    if text is not None and link not in text:
        write_atomic(out / "summary.txt", text.rstrip("\n") + "\n\n" + link + "\n")
    html = _read(out / "summary.html")
    if html is not None and f'href="{HTML_NAME}"' not in html and HTML_ANCHOR in html:
        paragraph = f'<p><a href="{HTML_NAME}">{HTML_LINK_TEXT}</a></p>\n'
        write_atomic(out / "summary.html", html.replace(HTML_ANCHOR, paragraph + HTML_ANCHOR, 1))


def _read(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8") if path.is_file() else None
    except (OSError, UnicodeDecodeError):
        return None
