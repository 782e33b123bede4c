"""Gradescope: the same engine on Gradescope's machines.

``python -m grader gradescope build --out DIR`` writes ``setup.sh``,
``run_autograder`` and ``autograder.zip`` (those two plus the kit's source) to
upload as a Gradescope "programming assignment" autograder.  On Gradescope,
``setup.sh`` installs the dependencies into a virtual environment (each pinned to
the version the course was built with, every path under ``$AUTOGRADER_ROOT``,
default ``/autograder``) and makes the source readable by root only (inside
Gradescope's container user namespaces are usually not available, so the sandbox
runs at the ``uid`` level and relies on file permissions); ``run_autograder``
calls ``python -m grader gradescope run``, which grades ``/autograder/submission``
as one student and writes ``/autograder/results/results.json`` (and nothing else
there): one test per question, numbered and tagged per notebook, with ``score``, ``max_score``
(rounded as the gradebook rounds them), ``output`` (the question's feedback in
Markdown, ``output_format`` ``md``; hidden cases without their answers),
``execution_time``, and "nothing submitted" said in words.  The metadata of
``submission_metadata.json`` is recorded in ``extra_data`` (lateness is the late
policy's to judge; until it lands a late submission is only said to be late).
A grader failure writes no score and exits 3.  The build carries this course's
secret (``course-secret``, root-only on Gradescope; ``--own-secret`` leaves it out),
so Gradescope's hidden cases are the ones a local regrade uses; ``extra_data``
records their fingerprint.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import sys
import tempfile
import tomllib
import zipfile
from pathlib import Path

from assignments.questions import NOTEBOOKS, TOPICS, get_question
from grader.engine.pipeline import StudentGrade, grade_class
from grader.engine.report import num, write_atomic
from grader.engine.report.model import feedback
from grader.engine.report.render import gradescope_overview, gradescope_test
from grader.errors import GradescopeLayoutError

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ("assignments", "solutions", "grader")

SETUP_SH = """#!/usr/bin/env bash
# Gradescope runs this once, as root, when it builds the autograder image.
# The kit needs Python >= 3.11; Gradescope's default images ship an older python3
# (Ubuntu 22.04: 3.10), so an older one is replaced by an installed 3.11.
set -euo pipefail
ROOT="${{AUTOGRADER_ROOT:-/autograder}}"
cd "$ROOT/source" 2>/dev/null || true
new_enough() {{ "$1" -c 'import sys; sys.exit(sys.version_info < (3, 11))' >/dev/null 2>&1; }}
find_python() {{
  for cand in python3.13 python3.12 python3.11 python3; do
    if command -v "$cand" >/dev/null && new_enough "$(command -v "$cand")"; then
      command -v "$cand"
      return 0
    fi
  done
  return 1
}}
install_311() {{
  apt-get update && apt-get install -y python3.11 python3.11-venv && return 0
  apt-get install -y software-properties-common && add-apt-repository -y ppa:deadsnakes/ppa &&
    apt-get update && apt-get install -y python3.11 python3.11-venv
}}
if ! PY="$(find_python)"; then
  echo "setup.sh: python3 is older than 3.11 here; installing python3.11" >&2
  install_311 || true
  PY="$(find_python)" || {{
    echo "setup.sh: could not install Python >= 3.11; choose a newer Gradescope base image" >&2
    exit 1
  }}
fi
echo "setup.sh: using $PY ($("$PY" --version 2>&1))"
if [ -n "${{RLGRADER_SETUP_ONLY_PYTHON:-}}" ]; then exit 0; fi
"$PY" -m venv "$ROOT/venv"
# the versions the course was built and tested with, pinned
"$ROOT/venv/bin/pip" install --no-cache-dir --quiet {deps}
# The reference, the hidden cases and the course secret: readable by root only (the
# sandbox drops to an unprivileged uid before it runs a student's code).
chmod -R go-rwx "$ROOT/source"
mkdir -p -m 0700 "$ROOT/grader-cache"
if [ -f "$ROOT/source/{secret}" ]; then export RLGRADER_SECRET_FILE="$ROOT/source/{secret}"; fi
cd "$ROOT/source" && RLGRADER_CACHE="$ROOT/grader-cache" "$ROOT/venv/bin/python" \\
  -c "from grader.engine.pipeline import prepare, select_questions; prepare(select_questions(None))"
"""

RUN_AUTOGRADER = """#!/usr/bin/env bash
# Gradescope runs this for every submission.
set -euo pipefail
ROOT="${{AUTOGRADER_ROOT:-/autograder}}"
cd "$ROOT/source"
export RLGRADER_CACHE="${{RLGRADER_CACHE:-$ROOT/grader-cache}}"
# the course's own secret, when the build carried it: the same hidden cases as at home
if [ -f "$ROOT/source/{secret}" ]; then export RLGRADER_SECRET_FILE="$ROOT/source/{secret}"; fi
late=()  # the late policy `gradescope build --late-penalty` put beside the source
policy="$ROOT/source/late-policy.json"
if [ -f "$policy" ]; then late=(--late-policy "$policy"); fi
exec "${{PYTHON:-$ROOT/venv/bin/python}}" -m grader gradescope run --root "$ROOT" \
  ${{late[@]+"${{late[@]}}"}}
"""


#: the course secret's file in the autograder's source (root only on Gradescope)
SECRET_FILE = "course-secret"


def _dependencies() -> list[str]:
    """The kit's dependencies, each pinned to the version installed here (the one the
    course was built and tested with); a range where it is not installed."""
    from importlib import metadata

    data = tomllib.loads((REPO / "pyproject.toml").read_text())
    pinned = []
    for spec in data["project"]["dependencies"]:
        name = re.match(r"[A-Za-z0-9_.-]+", spec).group(0)
        try:
            pinned.append(f"{name}=={metadata.version(name)}")
        except metadata.PackageNotFoundError:
            pinned.append(spec)
    return pinned


def build(
    out: str | os.PathLike,
    late_percent: float | None = None,
    late_unit: str = "day",
    carry_secret: bool = True,
) -> int:
    """Write ``setup.sh``, ``run_autograder`` and ``autograder.zip`` into ``out``; with
    ``late_percent``, the late policy (its deadline is the assignment's due date on
    Gradescope) goes into the zip as ``late-policy.json``; with ``carry_secret`` (the
    default) this course's secret goes into it as :data:`SECRET_FILE`, so Gradescope
    grades with the hidden cases a local regrade uses (setup.sh makes it root-only)."""
    from grader.engine.judge import secret

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    deps = " ".join(f"'{d}'" for d in _dependencies())
    files = {
        "setup.sh": SETUP_SH.format(deps=deps, secret=SECRET_FILE),
        "run_autograder": RUN_AUTOGRADER.format(secret=SECRET_FILE),
    }
    private = {SECRET_FILE: f"{secret.course_secret():032x}\n"} if carry_secret else {}
    if late_percent is not None:
        policy = {"percent": float(late_percent), "unit": late_unit}
        files["late-policy.json"] = json.dumps(policy, indent=1) + "\n"
    for name, text in files.items():
        write_atomic(out / name, text)
        os.chmod(out / name, 0o755)
    tmp = out / "autograder.zip.tmp"
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, text in files.items():
            info = zipfile.ZipInfo(name, date_time=(2024, 1, 1, 0, 0, 0))
            info.external_attr = 0o755 << 16
            zf.writestr(info, text)
        for name, text in private.items():
            info = zipfile.ZipInfo(name, date_time=(2024, 1, 1, 0, 0, 0))
            info.external_attr = 0o600 << 16
            zf.writestr(info, text)
        for extra in ("pyproject.toml", "README.md"):
            if (REPO / extra).is_file():
                zf.write(REPO / extra, extra)
        for pkg in PACKAGES:
            for path in sorted((REPO / pkg).rglob("*")):
                if path.is_file() and "__pycache__" not in path.parts:
                    zf.write(path, path.relative_to(REPO).as_posix())
    os.replace(tmp, out / "autograder.zip")
    print(
        f"wrote {out}/setup.sh, {out}/run_autograder and {out}/autograder.zip "
        "(upload the zip as the autograder)"
    )
    if carry_secret:
        print(MSG_SECRET_CARRIED.format(fingerprint=secret.fingerprint()))
    return 0


MSG_SECRET_CARRIED = (
    "the zip carries this course's secret (hidden cases {fingerprint}): Gradescope and a "
    "local regrade use the same hidden cases; keep the zip private (--own-secret: not carried)"
)


MSG_NOTHING_SUBMITTED = (
    "Nothing was submitted: no notebook (.ipynb) or zip was found in your upload. "
    "Upload your notebooks ({names}) and submit again."
)
MSG_LATE = "Submitted {when}; the due date was {due}."


def read_metadata(root: Path) -> dict:
    """What ``submission_metadata.json`` says that grading records: the submission's
    time, the due dates, the users (lateness itself belongs to the late policy)."""
    try:
        d = json.loads((root / "submission_metadata.json").read_text())
    except (OSError, ValueError):
        return {}
    if not isinstance(d, dict):
        return {}
    assignment = d.get("assignment") if isinstance(d.get("assignment"), dict) else {}
    users = d.get("users") if isinstance(d.get("users"), list) else []
    return {
        "submission_id": d.get("id"),
        "created_at": d.get("created_at"),
        "due_date": assignment.get("due_date"),
        "late_due_date": assignment.get("late_due_date"),
        "users": [u.get("email") or u.get("name") for u in users if isinstance(u, dict)],
    }


def _is_late(meta: dict) -> bool:
    from datetime import datetime

    try:
        return datetime.fromisoformat(meta["created_at"]) > datetime.fromisoformat(meta["due_date"])
    except (KeyError, TypeError, ValueError):
        return False


def results_json(
    grade: StudentGrade,
    isolation: str,
    seconds: float = 0.0,
    meta: dict | None = None,
    submitted: bool = True,
) -> dict:
    """Gradescope's results.json for one student: one test per question, numbered
    ``<notebook>.<question>`` and tagged with its topic, so they group per notebook;
    scores rounded as the gradebook rounds them; feedback in Markdown."""
    meta = meta or {}
    tests = []
    topic_numbers = {t: i for i, t in enumerate(TOPICS, start=1)}
    per_topic: dict[str, int] = {}
    fb = feedback(grade)  # the same model as feedback.html: its rendering for Gradescope
    views = {v.qid: v for v in fb.questions}
    for qid, q in grade.questions.items():
        question = get_question(qid)
        topic = qid.split(".")[0]
        per_topic[topic] = per_topic.get(topic, 0) + 1
        notebook = grade.notebooks.get(topic) or NOTEBOOKS.get(topic, topic)
        tests.append(
            {
                "name": f"{qid}: {question.summary}",
                "name_format": "text",
                "number": f"{topic_numbers[topic]}.{per_topic[topic]}",
                "score": float(num(q.points)),
                "max_score": float(num(q.max_points)),
                "status": "passed" if q.status == "passed" else "failed",
                "output": gradescope_test(views[qid], notebook),
                "output_format": "md",
                "tags": [topic],
                "visibility": "visible",
            }
        )
    lines = [f"**Total: {num(grade.total)} / {num(grade.max_total)}**"]
    if grade.penalty:
        lines.append(f"**After the late penalty: {num(grade.final)} / {num(grade.max_total)}**")
    if not submitted:
        names = ", ".join(NOTEBOOKS[t] for t in TOPICS)
        lines.insert(0, MSG_NOTHING_SUBMITTED.format(names=names))
    if not grade.penalty and meta.get("created_at") and meta.get("due_date") and _is_late(meta):
        lines.append(MSG_LATE.format(when=meta["created_at"], due=meta["due_date"]))
    lines.append(gradescope_overview(fb))
    return {
        "score": float(num(grade.final)),
        "execution_time": max(1, round(seconds)),
        "output": "\n\n".join(lines),
        "output_format": "md",
        "test_output_format": "md",
        "visibility": "visible",
        "stdout_visibility": "hidden",
        "tests": tests,
        "extra_data": {
            "isolation": isolation,
            "submission": meta,
            "hidden_cases": _fingerprint(),
        },
    }


def _fingerprint() -> str:
    from grader.engine.judge import secret

    return secret.fingerprint()


def _submitted(submission: Path) -> bool:
    return any(
        p.is_file() and p.suffix.lower() in (".ipynb", ".zip") for p in submission.rglob("*")
    )


def apply_late_policy(grade: StudentGrade, meta: dict, policy_file: Path | None) -> None:
    """The late policy on a Gradescope submission: the deadline is the assignment's
    due date, the time handed in Gradescope's ``created_at`` (both from
    ``submission_metadata.json``); the deduction goes into ``grade.penalty`` and a
    note says how it was computed (:func:`grader.engine.late.penalty_of`)."""
    from datetime import datetime

    from grader.engine.late import LatePolicy, LatePolicyError, parse_deadline, penalty_of

    if policy_file is None or not (meta.get("due_date") and meta.get("created_at")):
        return
    try:
        d = json.loads(Path(policy_file).read_text())
        policy = LatePolicy(parse_deadline(meta["due_date"]), float(d["percent"]), d["unit"])
        grade.submitted_at = datetime.fromisoformat(str(meta["created_at"])[:64]).timestamp()
    except (OSError, ValueError, KeyError, TypeError, OverflowError, LatePolicyError) as exc:
        raise GradescopeLayoutError(
            f"the late policy {policy_file} cannot be used: {exc}"
        ) from None
    grade.submitted_from, grade.late = "lms", None
    grade.penalty, note = penalty_of(grade, policy)
    if note:
        grade.notes.append(note)


def run(root: str | os.PathLike = "/autograder", late_policy: Path | None = None) -> int:
    """Grade ``root/submission`` (one student) into ``root/results/results.json``;
    nothing else is written to ``root/results``."""
    root = Path(root)
    submission = root / "submission"
    if not submission.is_dir():
        raise GradescopeLayoutError(
            f"{submission} does not exist: `gradescope run` expects Gradescope's layout "
            "(ROOT/submission with the student's files, ROOT/results for results.json)"
        )
    results = root / "results"
    results.mkdir(parents=True, exist_ok=True)
    meta = read_metadata(root)
    with tempfile.TemporaryDirectory(prefix="rlgrader-gs-") as tmp:
        subs = Path(tmp) / "submissions"
        shutil.copytree(submission, subs / "student", symlinks=True)
        book = grade_class(subs, Path(tmp) / "out", jobs=1, progress=False)
    grade = book.students[0]
    if grade.grader_error:  # ours: no score at all rather than a wrong one
        print(f"error: the grader failed on this submission: {grade.notes[-1]}", file=sys.stderr)
        return 3
    apply_late_policy(grade, meta, late_policy)
    data = results_json(grade, book.isolation, book.seconds, meta, _submitted(submission))
    write_atomic(results / "results.json", json.dumps(data, indent=1) + "\n")
    print(f"graded: {num(grade.total)} / {num(grade.max_total)}; wrote {results}/results.json")
    return 0


HELP = "Gradescope autograder: build its files, or run in it"


def add_parser(sub) -> None:
    gs = sub.add_parser("gradescope", help=HELP)
    gs_sub = gs.add_subparsers(dest="gs_command", metavar="ACTION")
    b = gs_sub.add_parser("build", help="write setup.sh, run_autograder and autograder.zip")
    b.add_argument("--out", default="out/gradescope", metavar="DIR")
    b.add_argument(
        "--late-penalty",
        type=float,
        metavar="PCT",
        help="deduct PCT%% of the maximum per started day (or hour) after the due date",
    )
    b.add_argument("--late-unit", choices=("day", "hour"), default="day")
    b.add_argument(
        "--own-secret",
        action="store_true",
        help="do not carry this course's secret into the zip (Gradescope then makes its "
        "own, and its hidden cases differ from a local regrade's)",
    )
    r = gs_sub.add_parser("run", help="grade ROOT/submission into ROOT/results/results.json")
    r.add_argument(
        "--root",
        default="/autograder",
        metavar="DIR",
        help="the autograder root (default /autograder)",
    )
    r.add_argument("--late-policy", metavar="FILE", help="late-policy.json written by build")


def main(args, parser) -> int:
    from grader.commands.paths import existing_folder, output_folder

    if args.gs_command == "build":
        return build(
            output_folder(args.out, "the output folder --out"),
            args.late_penalty,
            args.late_unit,
            carry_secret=not args.own_secret,
        )
    if args.gs_command == "run":
        policy = Path(args.late_policy) if args.late_policy else None
        return run(existing_folder(args.root, "the autograder root --root"), policy)
    parser.error("gradescope needs an action: build or run")
    return 2
