"""Stage 1, intake: find every student's notebooks (LMS downloads, folders, zips, renamed).

:mod:`.collect` recognises the class's layout (:mod:`.layouts`: Canvas, Moodle,
Gradescope, loose or as the class archive) and :mod:`.identity` gives every
person one distinct id.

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

from grader.engine.intake.collect import (
    MSG_OUT_INSIDE,
    MSG_SUBS_INSIDE,
    ClassIntake,
    check_output_folder,
    discover,
    discover_class,
)
from grader.engine.intake.identity import NOTE_COLLISION
from grader.engine.intake.match import (
    MSG_EMPTY,
    MSG_MISSING,
    MSG_NOT_JSON,
    MSG_NOT_NOTEBOOK,
    NOTE_DUPLICATE,
    NOTE_RENAMED,
    TopicNotebook,
    match_topics,
    parse_notebook,
)
from grader.engine.intake.people import MSG_LOOSE
from grader.engine.intake.read import (
    MAX_DEPTH,
    MAX_NOTEBOOK_BYTES,
    MAX_NOTEBOOKS,
    MAX_ZIP_MEMBERS,
    MAX_ZIP_TOTAL_BYTES,
    MSG_BAD_ZIP,
    MSG_SYMLINK,
    MSG_TOO_DEEP,
    MSG_TOO_LARGE,
    NOTE_BOTH,
    NotebookFile,
    Submission,
    read_folder,
    read_zip_bytes,
    read_zip_file,
    safe_student_id,
)

__all__ = [
    "MSG_LOOSE",
    "MSG_OUT_INSIDE",
    "MSG_SUBS_INSIDE",
    "MSG_TOO_DEEP",
    "NOTE_COLLISION",
    "ClassIntake",
    "check_output_folder",
    "discover_class",
    "MAX_DEPTH",
    "MAX_NOTEBOOKS",
    "MAX_NOTEBOOK_BYTES",
    "MAX_ZIP_MEMBERS",
    "MAX_ZIP_TOTAL_BYTES",
    "MSG_BAD_ZIP",
    "MSG_EMPTY",
    "MSG_MISSING",
    "MSG_NOT_JSON",
    "MSG_NOT_NOTEBOOK",
    "MSG_SYMLINK",
    "MSG_TOO_LARGE",
    "NOTE_BOTH",
    "NOTE_DUPLICATE",
    "NOTE_RENAMED",
    "NotebookFile",
    "Submission",
    "TopicNotebook",
    "discover",
    "match_topics",
    "parse_notebook",
    "read_folder",
    "read_zip_bytes",
    "read_zip_file",
    "safe_student_id",
]
