"""Student text made safe for each file it reaches: CSV cells, Markdown, plain text.

Much of what the report writes is the student's own text: printed output,
exception messages and type names, notes on their cells, file and folder names,
the name the LMS gives them.  Each kind of output gets its escaping here, applied
where the file is written (the templates' engines and the CSV writers), so that no
field can be forgotten:

* :func:`csv_cell`: a text cell that a spreadsheet would run as a formula (one
  starting with ``= + - @``, a tab or a carriage return; OWASP "CSV injection")
  gets a leading apostrophe; the numbers the grader writes are left alone;
* :func:`plain`: one line without control characters (ANSI escapes, bells, NUL,
  carriage returns, the C1 range): a line of ``summary.txt`` or of the terminal
  cannot move the cursor, clear the screen, recolour or overwrite what it follows;
* :func:`md_inline`: the same line, and it starts no Markdown block (no heading,
  quote, list, fence or table row), opens no HTML tag and no code span;
* :func:`md_code`: an inline code span that no backtick inside can close;
* :func:`md_block`: a fenced block that no line inside can close;
* :func:`json_text`: ``gradebook.json`` with the controls ``json`` leaves raw escaped.

Every escaped value is text of the student's; the grader's own words (message
templates) pass through the same functions unchanged, so they are safe by
construction, not by a list of fields.
"""

from __future__ import annotations

import csv
import json
import re

from markupsafe import Markup

#: C0 controls but tab and newline, DEL, and the C1 range (U+0080..U+009F; U+009B is CSI)
_CONTROLS = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f]")
#: ANSI escape sequences, removed whole (not just their ESC)
_ANSI = re.compile(r"\x1b(?:\[[0-?]*[ -/]*[@-~]|\][^\x07\x1b]*(?:\x07|\x1b\\)?|[@-Z\\-_])")
#: what a spreadsheet reads as the start of a formula
FORMULA_START = ("=", "+", "-", "@", "\t", "\r", "\n")
#: a line that starts a Markdown block: heading, quote, list, fence, table, setext, HTML
#: (digits only with the dot or parenthesis and the space of a list item: ``0.5`` is text)
_BLOCK_START = re.compile(r"^(?:[#>*+=|~:-]|\d+(?=[.)](?:\s|$)))")
#: characters escaped in Markdown text (HTML, code spans, the escape itself, table cells)
_MD_ESCAPES = {"\\": "\\\\", "`": "\\`", "|": "\\|", "&": "&amp;", "<": "&lt;", ">": "&gt;"}
_MD_CHAR = re.compile("|".join(re.escape(c) for c in _MD_ESCAPES))


class Safe(str):
    """Text a filter already made safe for Markdown (:func:`md_code`, :func:`md_block`)."""


def _text(value: object) -> str:
    s = value if isinstance(value, str) else str(value)
    return s.encode("utf-8", "replace").decode("utf-8")  # lone surrogates become '?'


def strip_controls(value: object, keep_newlines: bool = False) -> str:
    """``value`` without ANSI sequences and control characters (newlines kept if asked)."""
    s = _ANSI.sub("", _text(value))
    if not keep_newlines:
        s = s.replace("\r\n", "\n")
        return _CONTROLS.sub("", s.replace("\n", " ").replace("\t", " "))
    return _CONTROLS.sub("", s.replace("\r\n", "\n"))


def plain(value: object) -> str:
    """One line of plain text: no control characters, no line breaks."""
    return strip_controls(value)


def csv_cell(value: object) -> object:
    """A CSV cell a spreadsheet shows as text: numbers as they are; text on one line
    (controls removed), with an apostrophe before a leading formula character."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return value
    s = strip_controls(value)
    if s.lstrip().startswith(FORMULA_START) and not _is_number(s):  # " =1" is one too
        return "'" + s
    return s


def _is_number(s: str) -> bool:
    """``-0.5`` is a number a spreadsheet may read as one; ``-2+3`` or ``=1`` is not."""
    return re.fullmatch(r"[+-]?\d+(?:\.\d+)?(?:[eE][+-]?\d+)?", s) is not None


def html_text(value: object) -> object:
    """A value for the HTML template, before its engine escapes it: controls removed
    (lines kept, for ``<pre>``); the template's own markup (the CSS) untouched."""
    return value if isinstance(value, Markup) else strip_controls(value, keep_newlines=True)


def md_inline(value: object) -> str:
    """Text inside one line of Markdown: one line, HTML and code spans escaped, and a
    leading block marker escaped (``# x`` is text, not a heading)."""
    if isinstance(value, Safe):
        return str(value)
    s = " ".join(strip_controls(value).split())
    s = _MD_CHAR.sub(lambda m: _MD_ESCAPES[m.group()], s)
    m = _BLOCK_START.match(s)
    if m is None:
        return s
    if s[0].isdigit():  # "1. x" -> "1\\. x": a digit cannot be escaped, its dot can
        return s[: m.end()] + "\\" + s[m.end() :]
    return "\\" + s


def md_code(value: object) -> Safe:
    """An inline code span of ``value`` (one line), fenced by more backticks than any
    run inside it, as CommonMark allows."""
    s = " ".join(strip_controls(value).split())
    longest = max((len(r) for r in re.findall(r"`+", s)), default=0)
    fence = "`" * (longest + 1)
    pad = " " if s.startswith("`") or s.endswith("`") or longest else ""
    return Safe(f"{fence}{pad}{s}{pad}{fence}")


def md_block(value: object) -> Safe:
    """A fenced block of ``value`` (lines kept): the fence is longer than any run of
    backticks inside, so no line of it can close the block early."""
    s = strip_controls(value, keep_newlines=True).rstrip("\n")
    longest = max((len(r) for r in re.findall(r"`{3,}", s)), default=2)
    fence = "`" * (longest + 1)
    return Safe(f"{fence}\n{s}\n{fence}")


def json_text(data: object) -> str:
    """JSON with Unicode kept (names stay readable) but DEL and the C1 controls escaped
    too (``json`` escapes only C0): ``cat gradebook.json`` cannot send a CSI (U+009B)."""
    raw = json.dumps(data, indent=1, ensure_ascii=False) + "\n"
    return _C1.sub(lambda m: f"\\u{ord(m.group()):04x}", raw)


_C1 = re.compile(r"[\x7f-\x9f]")  # outside strings JSON has none: escaping is exact


class CsvWriter:
    """:func:`csv.writer` whose every cell goes through :func:`csv_cell`."""

    def __init__(self, buf, **kw):
        self._w = csv.writer(buf, **kw)

    def writerow(self, cells) -> None:
        self._w.writerow([csv_cell(c) for c in cells])
