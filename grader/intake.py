"""Find every student's notebooks: folders, zip files, renamed and broken notebooks.

``SUBMISSIONS/<student_id>/`` holds a student's notebooks (any depth, ``.zip``
files inside are opened too) and ``SUBMISSIONS/<student_id>.zip`` the same as a
zip.  Nothing is extracted to disk: a zip's notebooks are read into memory, with
limits on the number of members and on their (actual, not declared) sizes, so no
member path can point outside anything.  Symbolic links are not followed.

Each notebook file is matched to a topic by, in this order, its exact file name
(``01_bandits.ipynb``), its metadata (``rlcourse.topic``), its contents (which of
the topic's functions and answers it defines) and a loose file name match
(``Bandits-final.ipynb``, ``01_bandits (1).ipynb``).  A file that cannot be read
makes that topic's questions ``not_gradable`` with a message saying what to do.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
import stat
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import nbformat

from assignments.questions import NOTEBOOKS, TOPICS, questions_for
from grader.errors import SubmissionsNotFoundError

MAX_NOTEBOOK_BYTES = 30 * 1024**2
MAX_ZIP_MEMBERS = 2000
MAX_ZIP_TOTAL_BYTES = 200 * 1024**2
MAX_NOTEBOOKS = 40
MAX_DEPTH = 4

MSG_MISSING = (
    "no notebook for this topic was found (expected {filename}); submit it under that name"
)
MSG_EMPTY = "{file} is empty (0 bytes); save the notebook in Jupyter and submit it again"
MSG_NOT_UTF8 = "{file} is not a text file, so not a notebook; submit the .ipynb file Jupyter saves"
MSG_NOT_JSON = (
    "{file} is not valid notebook JSON ({detail}); it was probably damaged while "
    "editing or downloading. Open it in Jupyter: if it does not open, restore a "
    "checkpoint (File > Revert) or copy your answers into a fresh copy of {filename}"
)
MSG_NOT_NOTEBOOK = (
    "{file} is JSON but not a Jupyter notebook ({detail}); submit the .ipynb "
    "file that Jupyter saves (File > Download)"
)
MSG_TOO_LARGE = (
    "{file} is larger than {limit} MB; clear the outputs (Edit > Clear outputs "
    "of all cells), save and submit again"
)
MSG_BAD_ZIP = "{file} is not a readable zip file ({detail}); submit the notebooks themselves"
MSG_SYMLINK = "{file} is a symbolic link and was not read"
NOTE_DUPLICATE = "also found {other} for {topic}; graded {chosen}"
NOTE_RENAMED = "{file} was recognised as the {topic} notebook ({how})"
NOTE_BOTH = "{zip} was ignored: the folder {folder}/ holds this student's submission"


@dataclass
class NotebookFile:
    """One ``.ipynb`` file of a submission, read into memory."""

    name: str
    data: bytes | None = None
    problem: str | None = None


@dataclass
class Submission:
    """One student's files (not yet matched to topics)."""

    student: str
    source: str
    files: list[NotebookFile] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    problem: str | None = None  #: the whole submission is unreadable (a broken zip)

    @property
    def digest(self) -> str:
        """Content hash: the resume cache's key (names and bytes of every file)."""
        h = hashlib.sha256()
        for f in sorted(self.files, key=lambda f: f.name):
            h.update(f.name.encode() + b"\0")
            h.update(hashlib.sha256(f.data or b"").digest())
            h.update((f.problem or "").encode() + b"\0")
        h.update((self.problem or "").encode())
        return h.hexdigest()


@dataclass
class TopicNotebook:
    """The notebook graded for one topic, parsed, or why there is none."""

    topic: str
    file: str | None
    nb: dict | None
    problem: str | None
    notes: list[str] = field(default_factory=list)


# ------------------------------------------------------------------------ discovery
def safe_student_id(name: str) -> str:
    """A student id usable as a folder name (letters, digits, ``._-@+``)."""
    cleaned = re.sub(r"[^A-Za-z0-9._@+-]", "_", name).strip(".") or "student"
    return cleaned[:100]


def discover(root: str | os.PathLike) -> list[Submission]:
    """Every submission under ``root``, sorted by student id."""
    root = Path(root)
    if not root.is_dir():
        raise SubmissionsNotFoundError(
            f"{root} is not a folder. Give the folder that holds one sub-folder or one .zip "
            "file per student (SUBMISSIONS/<student_id>/*.ipynb or SUBMISSIONS/<student_id>.zip)."
        )
    subs: dict[str, Submission] = {}
    notes: dict[str, list[str]] = {}
    for entry in sorted(os.scandir(root), key=lambda e: e.name):
        if entry.name.startswith(".") or entry.name == "__MACOSX":
            continue
        if entry.is_dir(follow_symlinks=False):
            sid = safe_student_id(entry.name)
            subs[sid] = read_folder(Path(entry.path), sid)
        elif entry.is_file(follow_symlinks=False) and entry.name.lower().endswith(".zip"):
            sid = safe_student_id(entry.name[:-4])
            if sid in subs or (root / entry.name[:-4]).is_dir():
                notes.setdefault(sid, []).append(
                    NOTE_BOTH.format(zip=entry.name, folder=entry.name[:-4])
                )
                continue
            subs[sid] = read_zip_file(Path(entry.path), sid)
    for sid, extra in notes.items():
        if sid in subs:
            subs[sid].notes += extra
    if not subs:
        raise SubmissionsNotFoundError(
            f"{root} holds no submissions: expected one folder or one .zip file per student."
        )
    return [subs[k] for k in sorted(subs)]


def read_folder(path: Path, student: str) -> Submission:
    """A student's folder: its notebooks (and zip files) up to :data:`MAX_DEPTH` levels."""
    sub = Submission(student, str(path))
    for dirpath, dirnames, filenames in os.walk(path, followlinks=False):
        rel = Path(dirpath).relative_to(path)
        dirnames[:] = sorted(
            d
            for d in dirnames
            if not d.startswith(".") and d not in ("__MACOSX", ".ipynb_checkpoints")
        )
        if len(rel.parts) >= MAX_DEPTH:
            dirnames[:] = []
        for fname in sorted(filenames):
            if fname.startswith("."):
                continue
            full = Path(dirpath, fname)
            name = str(rel / fname) if rel.parts else fname
            lower = fname.lower()
            if not (lower.endswith(".ipynb") or lower.endswith(".zip")):
                continue
            st = os.lstat(full)
            if stat.S_ISLNK(st.st_mode):
                sub.files.append(NotebookFile(name, problem=MSG_SYMLINK.format(file=name)))
                continue
            if not stat.S_ISREG(st.st_mode):
                continue
            if lower.endswith(".zip"):
                inner = read_zip_bytes(
                    _read_capped(full, MAX_ZIP_TOTAL_BYTES) or b"", name, student
                )
                sub.files += [
                    NotebookFile(f"{name}/{f.name}", f.data, f.problem) for f in inner.files
                ]
                sub.notes += inner.notes + ([inner.problem] if inner.problem else [])
                continue
            if st.st_size > MAX_NOTEBOOK_BYTES:
                sub.files.append(
                    NotebookFile(
                        name,
                        problem=MSG_TOO_LARGE.format(
                            file=name, limit=MAX_NOTEBOOK_BYTES // 1024**2
                        ),
                    )
                )
                continue
            sub.files.append(NotebookFile(name, _read_capped(full, MAX_NOTEBOOK_BYTES)))
            if len(sub.files) >= MAX_NOTEBOOKS:
                return sub
    return sub


def _read_capped(path: Path, cap: int) -> bytes | None:
    with open(path, "rb") as f:
        data = f.read(cap + 1)
    return None if len(data) > cap else data


def read_zip_file(path: Path, student: str) -> Submission:
    data = _read_capped(path, MAX_ZIP_TOTAL_BYTES)
    if data is None:
        sub = Submission(student, str(path))
        sub.problem = MSG_BAD_ZIP.format(
            file=path.name, detail=f"larger than {MAX_ZIP_TOTAL_BYTES // 1024**2} MB"
        )
        return sub
    return read_zip_bytes(data, path.name, student, source=str(path))


def read_zip_bytes(data: bytes, name: str, student: str, source: str = "") -> Submission:
    """The notebooks in a zip archive, read into memory under the limits above."""
    sub = Submission(student, source or name)
    try:
        zf = zipfile.ZipFile(io.BytesIO(data))
        infos = zf.infolist()
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        sub.problem = MSG_BAD_ZIP.format(file=name, detail=str(exc) or type(exc).__name__)
        return sub
    if len(infos) > MAX_ZIP_MEMBERS:
        sub.problem = MSG_BAD_ZIP.format(file=name, detail=f"more than {MAX_ZIP_MEMBERS} files")
        return sub
    total = 0
    for info in sorted(infos, key=lambda i: i.filename):
        member = info.filename.replace("\\", "/")
        parts = [p for p in member.split("/") if p not in ("", ".")]
        if (
            info.is_dir()
            or not parts
            or ".." in parts
            or member.startswith("/")
            or any(p.startswith(".") or p == "__MACOSX" or p == ".ipynb_checkpoints" for p in parts)
            or not parts[-1].lower().endswith(".ipynb")
        ):
            continue
        if stat.S_ISLNK(info.external_attr >> 16):
            sub.files.append(
                NotebookFile("/".join(parts), problem=MSG_SYMLINK.format(file="/".join(parts)))
            )
            continue
        if len(sub.files) >= MAX_NOTEBOOKS:
            break
        rel = "/".join(parts)
        try:
            with zf.open(info) as f:
                content = f.read(MAX_NOTEBOOK_BYTES + 1)
        except (
            zipfile.BadZipFile,
            RuntimeError,
            OSError,
            ValueError,
            EOFError,
            NotImplementedError,
        ) as exc:
            sub.files.append(
                NotebookFile(
                    rel,
                    problem=MSG_BAD_ZIP.format(
                        file=f"{name}:{rel}", detail=str(exc) or type(exc).__name__
                    ),
                )
            )
            continue
        if len(content) > MAX_NOTEBOOK_BYTES:
            sub.files.append(
                NotebookFile(
                    rel, problem=MSG_TOO_LARGE.format(file=rel, limit=MAX_NOTEBOOK_BYTES // 1024**2)
                )
            )
            continue
        total += len(content)
        if total > MAX_ZIP_TOTAL_BYTES:
            sub.problem = MSG_BAD_ZIP.format(file=name, detail="too much data")
            return sub
        sub.files.append(NotebookFile(rel, content))
    return sub


# ------------------------------------------------------------------------ parsing
def parse_notebook(data: bytes, file: str, filename: str) -> tuple[dict | None, str | None]:
    """``(notebook, None)`` or ``(None, message)``; the message says what to do."""
    if not data.strip():
        return None, MSG_EMPTY.format(file=file)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return None, MSG_NOT_UTF8.format(file=file)
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        detail = f"{exc.msg} at line {exc.lineno}, column {exc.colno}"
        return None, MSG_NOT_JSON.format(file=file, detail=detail, filename=filename)
    except RecursionError:
        return None, MSG_NOT_JSON.format(file=file, detail="nested too deeply", filename=filename)
    if not isinstance(obj, dict):
        return None, MSG_NOT_NOTEBOOK.format(file=file, detail=f"a JSON {type(obj).__name__}")
    if not isinstance(obj.get("cells"), list) and not isinstance(obj.get("worksheets"), list):
        return None, MSG_NOT_NOTEBOOK.format(file=file, detail="it has no 'cells'")
    try:
        nb = nbformat.reads(text, as_version=4, capture_validation_error={})
        if isinstance(nb.get("cells"), list):
            return nb, None
    except Exception:  # noqa: BLE001 -- nbformat raises many kinds; fall back to the JSON
        pass
    if isinstance(obj.get("cells"), list):
        return obj, None
    return None, MSG_NOT_NOTEBOOK.format(file=file, detail="an old format that cannot be read")


# ------------------------------------------------------------------------ matching
def _topic_names(topic: str) -> set[str]:
    return {q.name for q in questions_for(topic)}


_DEF = re.compile(r"^(?:def|async def)\s+(\w+)|^(ANSWER_\w+)\s*[:=]", re.M)


def _content_topic(nb: dict) -> tuple[str | None, int]:
    names: set[str] = set()
    for cell in nb.get("cells", []):
        if isinstance(cell, dict) and cell.get("cell_type") == "code":
            src = cell.get("source", "")
            src = "".join(src) if isinstance(src, list) else src
            if isinstance(src, str):
                names |= {a or b for a, b in _DEF.findall(src)}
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
            else parse_notebook(f.data, f.name, base)
        )
        topic, how, tier, score = None, "", 9, 0
        if base in NOTEBOOKS.values():
            topic = next(t for t, n in NOTEBOOKS.items() if n == base)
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
        key = (nb is None, tier, -score, f.name)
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
        notes = [
            NOTE_DUPLICATE.format(other=o[1].name, topic=filename, chosen=f.name) for o in others
        ]
        if Path(f.name).name != filename and nb is not None:
            notes.insert(0, NOTE_RENAMED.format(file=f.name, topic=topic, how=how))
        out[topic] = TopicNotebook(topic, f.name, nb, problem, notes)
    return out


def describe(nb: Any) -> str:  # pragma: no cover - debugging aid
    return f"notebook with {len(nb.get('cells', []))} cells"
