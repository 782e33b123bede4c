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
  and every Unicode format character (category Cf: the bidi overrides and
  isolates U+202A..U+202E and U+2066..U+2069, zero-width U+200B..U+200D, U+FEFF,
  tags...) shown as ``<U+202E>``, so that nothing reorders or hides what a teacher
  reads (every output but ``gradebook.json``, where they stay as data);
* :func:`md_inline`: the same line, and it starts no Markdown block (no heading,
  quote, list, fence or table row), opens no HTML tag, no code span, no link
  and no image (the ``]`` of ``[text](url)``, ``![](url)``, ``[text][ref]`` and the
  ``[`` of a leading ``[ref]: url`` escaped);
* :func:`html_comment`: a comment an LMS stores as HTML (Moodle's feedback
  comment): one plain line, HTML escaped;
* :func:`md_code`: an inline code span that no backtick inside can close;
* :func:`md_block`: a fenced block that no line inside can close;
* :func:`json_text`: ``gradebook.json`` with the controls ``json`` leaves raw escaped.

Every escaped value is text of the student's; the grader's own words (message
templates) pass through the same functions unchanged, so they are safe by
construction, not by a list of fields.
"""

from __future__ import annotations

import csv
import html
import json
import re
import unicodedata

from markupsafe import Markup

#: C0 controls but tab and newline, DEL, and the C1 range (U+0080..U+009F; U+009B is CSI)
_CONTROLS = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f]")
#: ANSI escape sequences, removed whole (not just their ESC)
_ANSI = re.compile(r"\x1b(?:\[[0-?]*[ -/]*[@-~]|\][^\x07\x1b]*(?:\x07|\x1b\\)?|[@-Z\\-_])")
#: what a spreadsheet reads as the start of a formula
FORMULA_START = ("=", "+", "-", "@", "\t", "\r", "\n")
#: a line that starts a Markdown block: heading, quote, list, fence, table, setext, HTML,
#: a link reference definition (``[ref]: url`` makes every ``[ref]`` a link)
#: (digits only with the dot or parenthesis and the space of a list item: ``0.5`` is text)
_BLOCK_START = re.compile(r"^(?:[#>*+=|~:\[-]|\d+(?=[.)](?:\s|$)))")
#: characters escaped in Markdown text (HTML, code spans, the escape itself, table cells)
_MD_ESCAPES = {
    "\\": "\\\\",
    "`": "\\`",
    "|": "\\|",
    "&": "&amp;",
    "<": "&lt;",
    ">": "&gt;",
}
_MD_CHAR = re.compile("|".join(re.escape(c) for c in _MD_ESCAPES))
#: the bracket that closes a link's or an image's text: ``](url)``, ``][ref]`` (and
#: ``] (url)``, ``] [ref]`` as older renderers allow); escaped, no link is formed,
#: while ``V['B']`` or ``Q[2, 1]: ...`` stay as written
_LINK_CLOSE = re.compile(r"\](?=[ \t]*[(\[])")


class Safe(str):
    """Text a filter already made safe for Markdown (:func:`md_code`, :func:`md_block`)."""


def _text(value: object) -> str:
    s = value if isinstance(value, str) else str(value)
    return s.encode("utf-8", "replace").decode("utf-8")  # lone surrogates become '?'


#: a run of characters of which some may be format characters (the fast path skips
#: text that holds none of the ranges they come from)
_MAYBE_FORMAT = re.compile(
    r"[\u00ad\u0600-\u0605\u061c\u06dd\u070f\u0890-\u08e2\u180e"
    r"\u200b-\u200f\u202a-\u202e\u2060-\u206f\ufeff\ufff9-\ufffb"
    r"\U000110bd-\U000110cd\U00013430-\U0001343f\U0001bca0-\U0001bca3"
    r"\U0001d173-\U0001d17a\U000e0001-\U000e007f]"
)


def show_format(value: object) -> str:
    """Every Unicode format character (category Cf) of ``value`` as ``<U+XXXX>``: a
    right-to-left override or a zero-width space is seen, never obeyed or hidden."""
    s = _text(value)
    return _MAYBE_FORMAT.sub(
        lambda m: (
            f"<U+{ord(m.group()):04X}>" if unicodedata.category(m.group()) == "Cf" else m.group()
        ),
        s,
    )


def strip_controls(value: object, keep_newlines: bool = False) -> str:
    """``value`` without ANSI sequences and control characters (newlines kept if asked),
    its format characters shown (:func:`show_format`)."""
    s = show_format(_ANSI.sub("", _text(value)))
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
    s = _LINK_CLOSE.sub(r"\\]", s)
    m = _BLOCK_START.match(s)
    if m is None:
        return s
    if s[0].isdigit():  # "1. x" -> "1\\. x": a digit cannot be escaped, its dot can
        return s[: m.end()] + "\\" + s[m.end() :]
    return "\\" + s


def html_comment(value: object) -> str:
    """A comment an LMS stores and shows as HTML (Moodle's "Feedback comments"): one
    plain line, its HTML escaped (a file name ``<img src=x onerror=...>`` is text)."""
    return html.escape(plain(value), quote=False)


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
