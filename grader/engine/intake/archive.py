"""A class download as one zip: its wrapping folders, and the items of its people.

Canvas's ``submissions.zip`` (flat files), Moodle's download (folders, or flat
files), Gradescope's export (``assignment_<id>_export/`` with the metadata beside
the ``submission_<id>/`` folders), possibly under wrapping folders of its own.  A
person's zip inside it (a Canvas upload, a zip in a Moodle folder) is read as that
person's own files: nothing inside an upload is asked what layout it is.
"""

from __future__ import annotations

import io
import unicodedata
import zipfile

from grader.engine.intake.layouts import (
    GRADESCOPE_METADATA,
    canvas_file,
    gradescope_metadata,
    moodle_file,
    moodle_folder,
)
from grader.engine.intake.people import Item
from grader.engine.intake.read import (
    MAX_NOTEBOOK_BYTES,
    MAX_ZIP_MEMBERS,
    MAX_ZIP_TOTAL_BYTES,
    NotebookFile,
    Submission,
    directory_too_large,
    read_zip_bytes,
)

MAX_CLASS_NOTEBOOKS = 20000
#: wrapping folders looked through to find a download (the unzipped class zip inside
#: its own folder, zipped again, one more level)
MAX_WRAPPERS = 3
MSG_NOT_A_NOTEBOOK = (
    "{file} is not a notebook (.ipynb) and was not graded; submit the notebooks "
    "Jupyter saves (File > Download as > Notebook)"
)


def people_named(files: list[str], dirs: list[str]) -> tuple[str | None, int]:
    """The LMS layout the names of one level show, and how many people it names."""
    if GRADESCOPE_METADATA in files:
        return "gradescope", max(1, len(dirs))
    canvas = {c.person for c in map(canvas_file, files) if c is not None}
    moodle = {m.participant for m in map(moodle_folder, dirs) if m is not None}
    moodle |= {m.participant for m in map(moodle_file, files) if m is not None}
    if not canvas and not moodle:
        return None, 0
    return ("canvas", len(canvas)) if len(canvas) >= len(moodle) else ("moodle", len(moodle))


def without_folder(metadata: dict, items: list[Item], where: str) -> list[Item]:
    """A person for every submission the export's metadata lists without a folder of
    files: they handed something in, so they are in the gradebook (with nothing to
    grade), never left out."""
    have = {i.name for i in items if i.kind == "dir"}
    return [
        Item(name, "dir", Submission(name, f"{where}{name}"), meta=meta, where=where)
        for name, meta in sorted(metadata.items())
        if name not in have and meta.submitters
    ]


def _nfc(name: str) -> str:
    return unicodedata.normalize("NFC", name)


def zip_names(data: bytes) -> list[str] | None:
    if directory_too_large(data):
        return None
    try:
        return [n.replace("\\", "/") for n in zipfile.ZipFile(io.BytesIO(data)).namelist()]
    except (zipfile.BadZipFile, OSError, ValueError, EOFError):
        return None


def _zip_level(names: list[str], top: str) -> tuple[list[str], list[str]]:
    rel = [
        n[len(top) :]
        for n in names
        if n.startswith(top) and not any(p.startswith(".") or p == "__MACOSX" for p in n.split("/"))
    ]
    files = sorted({_nfc(n) for n in rel if n and "/" not in n})
    dirs = sorted({_nfc(n.split("/", 1)[0]) for n in rel if "/" in n.strip("/")})
    return files, dirs


def zip_root(names: list[str]) -> tuple[str, str | None, int]:
    """The wrapping folders of a zip (``assignment_77_export/``, ``submissions/``), the
    layout under them and how many people it names."""
    top = ""
    for _ in range(MAX_WRAPPERS + 1):
        files, dirs = _zip_level(names, top)
        layout, n = people_named(files, dirs)
        if n or files or len(dirs) != 1 or moodle_folder(dirs[0]):
            return top, layout, n
        top += dirs[0] + "/"
    return top, None, 0


def archive_items(data: bytes, name: str, where: str) -> list[Item]:
    """The items of a class download's zip: its flat files and its folders, under its
    wrapping folders; a person's zip inside it is read as that person's own files."""
    names = zip_names(data) or []
    top, _, _ = zip_root(names)
    whole = read_zip_bytes(data, name, name, max_notebooks=MAX_CLASS_NOTEBOOKS)
    metadata: dict = {}
    if top + GRADESCOPE_METADATA in names:
        with zipfile.ZipFile(io.BytesIO(data)) as zf, zf.open(top + GRADESCOPE_METADATA) as f:
            metadata = gradescope_metadata(f.read(MAX_NOTEBOOK_BYTES).decode("utf-8", "replace"))
    folders: dict[str, Item] = {}
    out: list[Item] = []

    def folder(head: str) -> Item:
        item = folders.get(head)
        if item is None:
            sub = Submission(head, f"{name}:{head}")
            item = folders[head] = Item(head, "dir", sub, where=where)
            item.meta = metadata.get(head)
            out.append(item)
        return item

    for f in whole.files:
        if top and not f.name.startswith(top):
            continue
        head, _, rest = f.name[len(top) :].partition("/")
        head = _nfc(head)
        if not rest:
            out.append(Item(head, "file", Submission(head, f"{name}:{head}", [f]), where=where))
            continue
        folder(head).sub.files.append(NotebookFile(rest, f.data, f.problem, attempt=f.attempt))
    for rel, member in _other_members(data, top):
        head, _, rest = rel.partition("/")
        head = _nfc(head)
        if not rest:  # a loose file of the archive (Canvas): a person of its own
            if member.data is not None:
                sub = read_zip_bytes(member.data, f"{name}:{head}", head)
                out.append(Item(head, "zip", sub, where=where))
            elif member.problem:
                sub = Submission(head, f"{name}:{head}", [member])
                out.append(Item(head, "file", sub, where=where))
            continue
        item = folder(head)  # a person whose folder may hold no notebook at all
        if member.data is not None:  # a zip inside the person's folder: their own files
            inner = read_zip_bytes(member.data, f"{name}:{rel}", head)
            item.sub.files += [
                NotebookFile(f"{rest}/{f.name}", f.data, f.problem, attempt=f.attempt)
                for f in inner.files
            ]
            item.sub.notes += inner.notes + ([inner.problem] if inner.problem else [])
        # other files in a person's folder (Moodle's onlinetext.html, a PDF) are left
        # alone, as in a folder on disk: the person is there, with what they handed in
    out += without_folder(metadata, out, where)
    if whole.problem:
        out.append(Item(name, "zip", Submission(name, name, problem=whole.problem), where=where))
    return out


def _other_members(data: bytes, top: str) -> list[tuple[str, NotebookFile]]:
    """The members of a class archive that are not notebooks: zips (read, as ``data``)
    and any other file (a ``problem`` saying it is no notebook), so that nobody whose
    submission is a zip, a script or a PDF disappears from the class."""
    if directory_too_large(data):
        return []
    try:
        zf = zipfile.ZipFile(io.BytesIO(data))
        infos = zf.infolist()
    except (zipfile.BadZipFile, OSError, ValueError, EOFError):
        return []
    out: list[tuple[str, NotebookFile]] = []
    for info in infos[:MAX_ZIP_MEMBERS]:
        member = info.filename.replace("\\", "/")
        if top and not member.startswith(top):
            continue
        parts = [p for p in member[len(top) :].split("/") if p]
        if (
            info.is_dir()
            or not parts
            or ".." in parts
            or any(p.startswith(".") or p == "__MACOSX" for p in parts)
            or parts[-1].lower().endswith(".ipynb")
            or parts == [GRADESCOPE_METADATA]
        ):
            continue
        rel = "/".join(parts)
        if parts[-1].lower().endswith(".zip") and info.file_size <= MAX_ZIP_TOTAL_BYTES:
            try:
                with zf.open(info) as f:
                    out.append((rel, NotebookFile(rel, f.read(MAX_ZIP_TOTAL_BYTES))))
                continue
            except (zipfile.BadZipFile, OSError, RuntimeError, ValueError, EOFError):
                pass
        out.append((rel, NotebookFile(rel, problem=MSG_NOT_A_NOTEBOOK.format(file=rel))))
    return out
