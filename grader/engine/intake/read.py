"""Reading the submissions: folders and zips, into memory, under limits.

Guards the grader's disk and memory against what a class hands in: nothing is
extracted to disk, a zip's members are read with caps on their number and their
actual (not declared) sizes, symbolic links are not followed, and a folder is
walked only to a fixed depth.
"""

from __future__ import annotations

import hashlib
import io
import os
import re
import stat
import struct
import unicodedata
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from grader.engine.intake.layouts import attempt_number

MAX_NOTEBOOK_BYTES = 30 * 1024**2
MAX_ZIP_MEMBERS = 2000
MAX_ZIP_TOTAL_BYTES = 200 * 1024**2
MAX_NOTEBOOKS = 40
#: everything one student's folder holds, all its zips together (a zip is counted
#: by what it expands to, so many small zips cannot add up past it)
MAX_STUDENT_BYTES = 200 * 1024**2
MAX_DEPTH = 4
#: the characters of a student id (a folder name, a gradebook key)
MAX_ID = 100

MSG_TOO_LARGE = (
    "{file} is larger than {limit} MB; clear the outputs (Edit > Clear outputs "
    "of all cells), save and submit again"
)
MSG_BAD_ZIP = "{file} is not a readable zip file ({detail}); submit the notebooks themselves"
MSG_SYMLINK = "{file} is a symbolic link and was not read"
MSG_STUDENT_FULL = (
    "{file} and what follows it were not read: this submission already holds "
    "{limit} MB or {count} notebooks, the most one student's are read; submit only "
    "the assignment's notebooks"
)
NOTE_BOTH = "{zip} was ignored: the folder {folder}/ holds this student's submission"
MSG_TOO_DEEP = (
    "{file} was not read: it is more than {limit} folders deep inside the submission; "
    "submit it at most {limit} folders down"
)
MAX_DEEP_SCAN = 2000  #: entries looked at below the depth limit, to report what is there
#: a zip member may expand to this many times its compressed size (notebooks, even
#: with images, compress less than 20:1; a zip bomb compresses 1000:1), and always
#: to BOMB_FLOOR bytes
MAX_RATIO = 200
BOMB_FLOOR = 1024**2
MSG_BOMB = (
    "{file} expands to more than {ratio} times its compressed size (a zip bomb?) and "
    "was not read; submit the notebook itself"
)
#: the bytes a zip's central directory may hold (an entry is 46 bytes, its name and its
#: extra fields): zipfile parses all of it before anything can count the members, and
#: 300,000 empty members (26 MB) cost 2 s and 160 MB
MAX_DIRECTORY_BYTES = MAX_ZIP_MEMBERS * 1024
NOTE_UNSAFE_PATH = (
    "{file} in {zip} was not read: its path leaves the archive (absolute or with '..'); "
    "zip the notebooks from their own folder"
)
NOTE_NESTED_ZIP = (
    "{file} in {zip} is a zip inside the zip and was not opened; submit the notebooks "
    "themselves, or one zip of them"
)


@dataclass
class NotebookFile:
    """One ``.ipynb`` file of a submission, read into memory."""

    name: str
    data: bytes | None = None
    problem: str | None = None
    attempt: int = 0  #: the LMS's attempt number (Canvas ``-1``, ``-2``; a copy's `` (1)``)
    mtime: float = 0.0  #: modification time on disk (0 for a zip's member: its date never counts)


@dataclass
class Submission:
    """One student's files (not yet matched to topics)."""

    student: str
    source: str
    files: list[NotebookFile] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    problem: str | None = None  #: the whole submission is unreadable (a broken zip)
    display_name: str = ""  #: the name as the LMS wrote it (Unicode kept)
    lms_id: str = ""  #: the LMS's own user id (Canvas user id, Moodle participant id, ...)
    late: bool | None = None  #: the LMS's own late marker, where it has one
    layout: str = "folder"  #: canvas | moodle | gradescope | folder | zip
    submitted_at: float | None = None  #: when it was handed in (epoch seconds)
    submitted_from: str = ""  #: lms (the LMS's own record) | files (modification times)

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


def encodable(text: str) -> str:
    """``text`` with its lone surrogates (``"\\udce9"`` in the JSON: no editor writes
    them, and no UTF-8 file can hold them) replaced by ``?``."""
    try:
        text.encode("utf-8")
        return text
    except UnicodeEncodeError:
        return text.encode("utf-8", "replace").decode("utf-8")


def printable(name: str) -> str:
    """A file name from a submission as one printable line: control characters (a
    newline, an ANSI escape) and lone surrogates become ``?``."""
    return re.sub(r"[\x00-\x1f\x7f-\x9f]", "?", encodable(name))


def safe_student_id(name: str) -> str:
    """A student id usable as a folder name: letters (any script, NFC), digits, ``._-@+``.

    ``José García-Núñez`` becomes ``José_García-Núñez``, not ``Jos__Garc_a-N__ez``.
    Two names may give one id (``Ann Lee``, ``Ann_Lee``): :mod:`.identity` keeps
    them apart.
    """
    name = unicodedata.normalize("NFC", name)
    cleaned = re.sub(r"[^\w.@+-]", "_", name).strip(".") or "student"
    return cleaned[:MAX_ID]


def read_folder(path: Path, student: str) -> Submission:
    """A student's folder: its notebooks (and zip files) up to :data:`MAX_DEPTH` levels,
    at most :data:`MAX_STUDENT_BYTES` and :data:`MAX_NOTEBOOKS` notebooks in all."""
    sub = Submission(student, str(path))
    archives = 0  #: bytes of zip files read (what they hold is counted apart)
    for dirpath, dirnames, filenames in os.walk(path, followlinks=False):
        rel = Path(dirpath).relative_to(path)
        dirnames[:] = sorted(
            d
            for d in dirnames
            if not d.startswith(".") and d not in ("__MACOSX", ".ipynb_checkpoints")
        )
        if len(rel.parts) >= MAX_DEPTH:
            for d in dirnames:
                sub.notes += _too_deep(Path(dirpath, d), path)
            dirnames[:] = []
        for fname in sorted(filenames):
            if fname.startswith("."):
                continue
            full = Path(dirpath, fname)
            name = printable(str(rel / fname) if rel.parts else fname)
            lower = fname.lower()
            if not (lower.endswith(".ipynb") or lower.endswith(".zip")):
                continue
            st = os.lstat(full)
            if stat.S_ISLNK(st.st_mode):
                sub.files.append(NotebookFile(name, problem=MSG_SYMLINK.format(file=name)))
                continue
            if not stat.S_ISREG(st.st_mode):
                continue
            used = sum(len(f.data or b"") for f in sub.files)
            if used >= MAX_STUDENT_BYTES or len(sub.files) >= MAX_NOTEBOOKS:
                sub.notes.append(full_note(name))
                return sub
            if lower.endswith(".zip"):
                archives += st.st_size
                if archives > 2 * MAX_STUDENT_BYTES:
                    sub.notes.append(full_note(name))
                    return sub
                inner = read_zip_bytes(
                    _read_capped(full, MAX_ZIP_TOTAL_BYTES) or b"",
                    name,
                    student,
                    max_notebooks=MAX_NOTEBOOKS - len(sub.files),
                    max_bytes=MAX_STUDENT_BYTES - used,
                )
                sub.files += [
                    NotebookFile(f"{name}/{f.name}", f.data, f.problem) for f in inner.files
                ]
                sub.notes += inner.notes + ([inner.problem] if inner.problem else [])
                continue
            if st.st_size > MAX_STUDENT_BYTES - used:
                sub.notes.append(full_note(name))
                return sub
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
            sub.files.append(
                NotebookFile(
                    name,
                    _read_capped(full, MAX_NOTEBOOK_BYTES),
                    attempt=attempt_number(fname),
                    mtime=st.st_mtime,
                )
            )
            if len(sub.files) >= MAX_NOTEBOOKS:
                return sub
    return sub


def full_note(name: str) -> str:
    """The note that a person's files stop at ``name`` (:data:`MSG_STUDENT_FULL`)."""
    return MSG_STUDENT_FULL.format(
        file=name, limit=MAX_STUDENT_BYTES // 1024**2, count=MAX_NOTEBOOKS
    )


def _too_deep(start: Path, top: Path) -> list[str]:
    """A note for every notebook below the depth limit (looked at, never read)."""
    notes: list[str] = []
    seen = 0
    for dirpath, dirnames, filenames in os.walk(start, followlinks=False):
        seen += len(dirnames) + len(filenames)
        for fname in sorted(filenames):
            if fname.lower().endswith(".ipynb") and not fname.startswith("."):
                rel = Path(dirpath, fname).relative_to(top).as_posix()
                notes.append(MSG_TOO_DEEP.format(file=rel, limit=MAX_DEPTH))
        if seen > MAX_DEEP_SCAN:
            break
    return notes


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


def directory_too_large(data: bytes) -> bool:
    """Does the zip's end record announce more than :data:`MAX_ZIP_MEMBERS` members or
    :data:`MAX_DIRECTORY_BYTES` of directory?  Read from the record (ZIP64 too), without
    parsing the directory: what zipfile would parse is what the record says."""
    floor, end = max(0, len(data) - 22 - 65535), len(data)
    while True:  # the last record whose comment runs to the end of the file
        end = data.rfind(b"PK\x05\x06", floor, end)
        if end < 0:
            return False  # no end record: zipfile refuses it itself
        (comment,) = struct.unpack("<H", data[end + 20 : end + 22].ljust(2, b"\0"))
        if end + 22 + comment == len(data):
            break
    entries, size = struct.unpack("<HI", data[end + 10 : end + 16])
    if entries == 0xFFFF or size == 0xFFFFFFFF:
        z64 = data.rfind(b"PK\x06\x06", 0, end)
        if z64 >= 0 and z64 + 48 <= len(data):
            entries, size = struct.unpack("<QQ", data[z64 + 32 : z64 + 48])
    return entries > MAX_ZIP_MEMBERS or size > MAX_DIRECTORY_BYTES


def read_zip_bytes(
    data: bytes,
    name: str,
    student: str,
    source: str = "",
    max_notebooks: int = MAX_NOTEBOOKS,
    max_bytes: int = MAX_ZIP_TOTAL_BYTES,
) -> Submission:
    """The notebooks in a zip archive, read into memory under the limits above.

    ``max_notebooks`` is raised for a whole-class archive (:mod:`.collect`);
    ``max_bytes`` is what the student's folder has left (:func:`read_folder`).
    """
    sub = Submission(student, source or name)
    if directory_too_large(data):
        sub.problem = MSG_BAD_ZIP.format(file=name, detail=f"more than {MAX_ZIP_MEMBERS} files")
        return sub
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
        member = printable(info.filename.replace("\\", "/"))
        parts = [p for p in member.split("/") if p not in ("", ".")]
        if info.is_dir() or not parts:
            continue
        kind = parts[-1].lower().rsplit(".", 1)[-1]
        if kind == "ipynb" and (".." in parts or member.startswith("/")):
            sub.notes.append(NOTE_UNSAFE_PATH.format(file=member, zip=name))
            continue
        if any(p.startswith(".") or p in ("__MACOSX", ".ipynb_checkpoints") for p in parts):
            continue
        if kind == "zip":
            sub.notes.append(NOTE_NESTED_ZIP.format(file="/".join(parts), zip=name))
            continue
        if kind != "ipynb":
            continue
        if stat.S_ISLNK(info.external_attr >> 16):
            sub.files.append(
                NotebookFile("/".join(parts), problem=MSG_SYMLINK.format(file="/".join(parts)))
            )
            continue
        if len(sub.files) >= max_notebooks:
            break
        rel = "/".join(parts)
        try:
            packed = max(min(info.compress_size, len(data)), 1)  # its header may lie
            cap = min(MAX_NOTEBOOK_BYTES, max(BOMB_FLOOR, MAX_RATIO * packed))
            with zf.open(info) as f:
                content = f.read(cap + 1)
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
        if len(content) > cap and cap < MAX_NOTEBOOK_BYTES:
            sub.files.append(
                NotebookFile(rel, problem=MSG_BOMB.format(file=f"{name}:{rel}", ratio=MAX_RATIO))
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
        if total > max_bytes:  # the student's folder is full: keep what fitted
            sub.problem = full_note(f"{name}:{rel}")
            return sub
        # no time: a zip member's date is whatever the zip's maker said (Canvas stamps
        # every member with the time the zip was made; a student's zip, any date)
        sub.files.append(NotebookFile(rel, content, attempt=attempt_number(parts[-1])))
    return sub
