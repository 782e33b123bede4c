"""Matching notebooks to topics, and parsing each one without trusting it.

Each notebook file is matched to a topic by, in this order, its exact file name
(``01_bandits.ipynb``), its metadata (``rlcourse.topic``), its contents (which of
the topic's functions and answers it defines) and a loose file name match
(``Bandits-final.ipynb``, ``01_bandits (1).ipynb``).  A file that cannot be read
(:func:`parse_notebook`) makes that topic's questions ``not_gradable`` with a
message saying what to do.

Only what grading needs is parsed: every candidate is read as JSON with its
outputs and attachments dropped (:func:`read_json_notebook`: a notebook of a
million tiny outputs costs what its JSON costs, not a schema validation of each),
and only the candidate chosen for a topic goes through nbformat's conversion and
validation (:func:`validated`).
"""

from __future__ import annotations

import json
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import nbformat

from assignments.questions import NOTEBOOKS, TOPICS, questions_for
from grader.engine.intake.layouts import strip_attempt
from grader.engine.intake.read import NotebookFile, Submission, encodable

MSG_NOT_UTF8 = "{file} is not a text file, so not a notebook; submit the .ipynb file Jupyter saves"
MSG_MISSING = (
    "no notebook for this topic was found (expected {filename}); submit it under that name"
)
MSG_EMPTY = "{file} is empty (0 bytes); save the notebook in Jupyter and submit it again"
MSG_NOT_JSON = (
    "{file} is not valid notebook JSON ({detail}); it was probably damaged while "
    "editing or downloading. Open it in Jupyter: if it does not open, restore a "
    "checkpoint (File > Revert) or copy your answers into a fresh copy of {filename}"
)
MSG_NOT_NOTEBOOK = (
    "{file} is JSON but not a Jupyter notebook ({detail}); submit the .ipynb "
    "file that Jupyter saves (File > Download)"
)
MSG_ZIP_AS_NOTEBOOK = (
    "{file} is a zip archive with a notebook's name, not a notebook; submit the .ipynb "
    "file itself (or the zip under a name ending in .zip)"
)
NOTE_TOO_MANY_CELLS = (
    "the notebook has {count} cells, more than the {limit} one may have; cells from "
    "{first} on were not read"
)
NOTE_DUPLICATE = (
    "also found {other} for {topic}; graded {chosen} (the latest attempt: by attempt number, "
    "then modification time), {other} was ignored"
)
NOTE_LATEST_UNREADABLE = (
    "your latest upload for {topic}, {latest}, could not be read ({problem}); graded "
    "{chosen}, an earlier upload, instead: upload a readable notebook again"
)
NOTE_RENAMED = "{file} was recognised as the {topic} notebook ({how})"


@dataclass
class TopicNotebook:
    """The notebook graded for one topic, parsed, or why there is none."""

    topic: str
    file: str | None
    nb: dict | None
    problem: str | None
    notes: list[str] = field(default_factory=list)


# ------------------------------------------------------------------------ discovery
# ------------------------------------------------------------------------ parsing
def parse_notebook(data: bytes, file: str, filename: str) -> tuple[dict | None, str | None]:
    """``(notebook, None)`` or ``(None, message)``; the message says what to do."""
    obj, problem = read_json_notebook(data, file, filename)
    return (None, problem) if obj is None else validated(obj, file)


#: what a cell holds that grading never reads (and nbformat would validate item by item)
UNREAD_CELL_KEYS = ("outputs", "attachments")
#: a notebook read by :func:`read_json_notebook`, not yet :func:`validated`
RAW_KEY = "_rlgrader_raw"


def _drop_unread(obj: dict) -> None:
    """The outputs and attachments of every cell (nbformat 4 and 3's worksheets) emptied."""
    sheets = obj.get("worksheets")
    groups = [obj.get("cells")]
    if isinstance(sheets, list):
        groups += [w.get("cells") for w in sheets if isinstance(w, dict)]
    for cells in groups:
        for cell in cells if isinstance(cells, list) else ():
            if isinstance(cell, dict):
                for key in UNREAD_CELL_KEYS:
                    if key in cell:
                        cell[key] = [] if key == "outputs" else {}
                if "execution_count" in cell:  # an output's counter: meaningless now
                    cell["execution_count"] = None


def read_json_notebook(data: bytes, file: str, filename: str) -> tuple[dict | None, str | None]:
    """``(the notebook's JSON, None)``, outputs dropped and not yet validated, or
    ``(None, message)``: enough to match it to a topic."""
    if not data.strip():
        return None, MSG_EMPTY.format(file=file)
    if data.startswith(b"PK\x03\x04"):
        return None, MSG_ZIP_AS_NOTEBOOK.format(file=file)
    try:  # UTF-8 (with or without its BOM), or UTF-16 as some Windows editors save it
        utf16 = data.startswith((b"\xff\xfe", b"\xfe\xff"))
        text = data.decode("utf-16" if utf16 else "utf-8-sig")
    except UnicodeDecodeError:
        return None, MSG_NOT_UTF8.format(file=file)
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        detail = f"{exc.msg} at line {exc.lineno}, column {exc.colno}"
        return None, MSG_NOT_JSON.format(file=file, detail=detail, filename=filename)
    except RecursionError:
        return None, MSG_NOT_JSON.format(file=file, detail="nested too deeply", filename=filename)
    except ValueError:  # an integer literal of thousands of digits
        return None, MSG_NOT_JSON.format(file=file, detail="a number too long", filename=filename)
    if not isinstance(obj, dict):
        return None, MSG_NOT_NOTEBOOK.format(file=file, detail=f"a JSON {type(obj).__name__}")
    if not isinstance(obj.get("cells"), list) and not isinstance(obj.get("worksheets"), list):
        return None, MSG_NOT_NOTEBOOK.format(file=file, detail="it has no 'cells'")
    _drop_unread(obj)
    obj.pop(NOTES_KEY, None)  # the grader's own notes are never read from a submission
    obj[RAW_KEY] = True
    if not isinstance(obj.get("cells"), list):  # nbformat 3: its cells only after conversion
        return validated(obj, file)
    return obj, None


def validated(obj: dict, file: str) -> tuple[dict | None, str | None]:
    """A notebook from :func:`read_json_notebook` as nbformat reads it (converted to
    version 4; a notebook nbformat refuses is graded on its JSON), well typed; a
    notebook already validated is returned as it is."""
    if not obj.pop(RAW_KEY, False):
        return obj, None
    cells = obj.get("cells")
    if isinstance(cells, list) and len(cells) > MAX_CELLS:
        # nbformat's validation of 10**5 cells costs seconds: the JSON is graded as is
        note = NOTE_TOO_MANY_CELLS.format(count=len(cells), limit=MAX_CELLS, first=MAX_CELLS + 1)
        obj["cells"] = cells[:MAX_CELLS]
        return _well_typed(obj, [note]), None
    try:
        with warnings.catch_warnings():  # missing ids, duplicate ids...: not the student's concern
            warnings.simplefilter("ignore")
            text = json.dumps(obj)
            nb = nbformat.reads(text, as_version=4, capture_validation_error={})
        if isinstance(nb.get("cells"), list):
            return _well_typed(nb), None
    except Exception:  # noqa: BLE001 -- nbformat raises many kinds; fall back to the JSON
        pass
    if isinstance(obj.get("cells"), list):
        return _well_typed(obj), None
    return None, MSG_NOT_NOTEBOOK.format(file=file, detail="an old format that cannot be read")


#: the most cells a notebook may have (the assignment's have about 30)
MAX_CELLS = 2000
#: the most code one cell may hold (the reference's largest cell is about 4 kB; a
#: cell far beyond this is pasted data or an attack, and parsing it would cost the
#: grader seconds and gigabytes)
MAX_CELL_CHARS = 64 * 1024
#: all code cells of a notebook together
MAX_CODE_CHARS = 1024 * 1024
NOTE_CELL_TOO_LARGE = (
    "cell {cell} holds {size} kB of code, more than the {limit} kB a cell may hold; "
    "it was not read (move data into a file of the kit or compute it)"
)
NOTE_CODE_TOO_LARGE = (
    "the notebook holds more than {limit} kB of code; cells from {cell} on were not read"
)
#: where :func:`_well_typed` leaves its notes for :func:`match_topics`
NOTES_KEY = "_rlgrader_intake_notes"


def _well_typed(nb: dict, notes: list[str] | None = None) -> dict:
    """``nb`` with only what the grader can read: cells that are objects, each with a
    text ``cell_type`` and a text ``source`` (a list of lines joined, items that are
    not text dropped: ``["x = 1\\n", 5]`` is ``"x = 1\\n"``) and a dict ``metadata``;
    a code cell over :data:`MAX_CELL_CHARS` (or past :data:`MAX_CODE_CHARS` in all)
    is emptied, with a note under :data:`NOTES_KEY`.  A notebook that passed through
    a broken tool is graded on what survives."""
    cells: list = []
    notes = list(notes or [])
    code = 0
    for cell in nb.get("cells", []):
        if not isinstance(cell, dict):
            continue
        cell["source"] = encodable(source_text(cell.get("source", "")))
        if not isinstance(cell.get("cell_type"), str):
            cell["cell_type"] = "raw"
        if cell["cell_type"] == "code":
            size = len(cell["source"])
            number = len(cells) + 1
            if size > MAX_CELL_CHARS:
                notes.append(
                    NOTE_CELL_TOO_LARGE.format(
                        cell=number, size=size // 1024, limit=MAX_CELL_CHARS // 1024
                    )
                )
                cell["source"] = ""
            elif code + size > MAX_CODE_CHARS:
                if not any(n.startswith("the notebook holds more") for n in notes):
                    notes.append(
                        NOTE_CODE_TOO_LARGE.format(limit=MAX_CODE_CHARS // 1024, cell=number)
                    )
                cell["source"] = ""
            code += len(cell["source"])
        if not isinstance(cell.get("metadata"), dict):
            cell["metadata"] = {}
        cells.append(cell)
    nb["cells"] = cells
    if not isinstance(nb.get("metadata"), dict):
        nb["metadata"] = {}
    if notes:
        nb[NOTES_KEY] = notes
    return nb


def source_text(source) -> str:
    """A cell's ``source`` as one text, as the grader reads it from a notebook no tool
    checked: a list of lines joined, items that are not text dropped; anything else
    that is not text is empty."""
    if isinstance(source, list):
        return "".join(s for s in source if isinstance(s, str))
    return source if isinstance(source, str) else ""


# ------------------------------------------------------------------------ matching
def _topic_names(topic: str) -> set[str]:
    return {q.name for q in questions_for(topic)}


_DEF = re.compile(r"^(?:def|async def)\s+(\w+)|^(ANSWER_\w+)\s*[:=]", re.M)


def _content_topic(nb: dict) -> tuple[str | None, int]:
    names: set[str] = set()
    for cell in nb.get("cells", []):
        if isinstance(cell, dict) and cell.get("cell_type") == "code":
            names |= {a or b for a, b in _DEF.findall(source_text(cell.get("source", "")))}
    best, score = None, 0
    for topic in TOPICS:
        n = len(names & _topic_names(topic))
        if n > score:
            best, score = topic, n
    return best, score


def _name_topic(name: str) -> str | None:
    stem = re.sub(r"\.ipynb$", "", Path(name).name, flags=re.I).lower()
    words = re.sub(r"[^a-z0-9]+", " ", stem)
    for topic, fname in NOTEBOOKS.items():
        number = fname[:2]
        if topic.replace("_", " ") in words or topic.replace("_", "") in words.replace(" ", ""):
            return topic
        if re.match(rf"0?{int(number)}(?!\d)", stem):
            return topic
    for topic in TOPICS:
        if topic.rstrip("s") in words:
            return topic
    return None


def match_topics(sub: Submission) -> dict[str, TopicNotebook]:
    """The notebook of every topic (or why there is none), with notes on renames."""
    candidates: dict[str, list[tuple[tuple, NotebookFile, dict | None, str | None, str]]] = {}
    for f in sub.files:
        base = Path(f.name).name
        nb, problem = (
            (None, f.problem)
            if f.problem or f.data is None
            else read_json_notebook(f.data, f.name, base)
        )
        topic, how, tier, score = None, "", 9, 0
        exact = strip_attempt(base)
        if exact in NOTEBOOKS.values():
            topic = next(t for t, n in NOTEBOOKS.items() if n == exact)
            tier, how = 0, "file name"
        if nb is not None:
            meta = (
                nb.get("metadata", {}).get("rlcourse", {})
                if isinstance(nb.get("metadata"), dict)
                else {}
            )
            meta_topic = meta.get("topic") if isinstance(meta, dict) else None
            content, score = _content_topic(nb)
            if topic is None and meta_topic in TOPICS:
                topic, tier, how = meta_topic, 1, "its metadata"
            elif topic is None and content is not None:
                topic, tier, how = content, 2, "the functions it defines"
        if topic is None:
            guess = _name_topic(base)
            if guess is not None:
                topic, tier, how = guess, 3, "its file name"
        if topic is None:
            sub.notes.append(
                f"{f.name} does not look like one of the assignment's notebooks; it was not graded"
            )
            continue
        # the latest attempt wins: the LMS's attempt number, then the file's time
        key = (nb is None, -f.attempt, -f.mtime, tier, -score, f.name)
        candidates.setdefault(topic, []).append((key, f, nb, problem, how))
    out: dict[str, TopicNotebook] = {}
    for topic in TOPICS:
        filename = NOTEBOOKS[topic]
        if sub.problem:
            out[topic] = TopicNotebook(topic, None, None, sub.problem)
            continue
        cands = sorted(candidates.get(topic, []), key=lambda c: c[0])
        if not cands:
            out[topic] = TopicNotebook(topic, None, None, MSG_MISSING.format(filename=filename))
            continue
        (key, f, nb, problem, how), others = cands[0], cands[1:]
        if nb is not None:  # only the notebook graded is validated
            nb, problem = validated(nb, f.name)
        # a later upload that cannot be read is said so, never passed over in silence
        # (a note on the submission as a whole: the student sees it whatever they earned)
        newer = [o for o in others if o[2] is None and o[0][1:3] < key[1:3]]
        sub.notes += [
            NOTE_LATEST_UNREADABLE.format(
                topic=filename, latest=o[1].name, problem=o[3] or "unreadable", chosen=f.name
            )
            for o in newer[:1]
        ]
        notes = [
            NOTE_DUPLICATE.format(other=o[1].name, topic=filename, chosen=f.name)
            for o in others
            if not newer or o is not newer[0]
        ]
        if strip_attempt(Path(f.name).name) != filename and nb is not None:
            notes.insert(0, NOTE_RENAMED.format(file=f.name, topic=topic, how=how))
        if nb is not None:
            notes += nb.pop(NOTES_KEY, [])
        out[topic] = TopicNotebook(topic, f.name, nb, problem, notes)
    return out


def describe(nb: Any) -> str:  # pragma: no cover - debugging aid
    return f"notebook with {len(nb.get('cells', []))} cells"
