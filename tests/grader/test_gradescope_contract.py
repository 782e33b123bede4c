"""The whole Gradescope contract, in a simulated /autograder tree: setup.sh's Python
check and install branch, results.json against the documented schema, nothing else
in results/, the metadata read, "nothing submitted" in words."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import jsonschema
import pytest
from conftest import notebook, write_class

from assignments.questions import NOTEBOOKS, TOPICS
from grader.commands import gradescope
from grader.engine.report.model import num

REPO = Path(__file__).resolve().parents[2]
SCHEMA = json.loads(
    (Path(__file__).parent / "fixtures" / "gradescope_results.schema.json").read_text()
)
METADATA = {
    "id": 123456,
    "created_at": "2026-07-02T10:00:00.000000-07:00",
    "assignment": {
        "due_date": "2026-07-01T23:00:00.000000-07:00",
        "late_due_date": None,
        "title": "RL kit",
        "total_points": "56.0",
    },
    "users": [{"email": "ann@example.com", "id": 1, "name": "Ann"}],
    "previous_submissions": [],
}


def _autograder(tmp_path: Path, files: dict) -> Path:
    root = tmp_path / "autograder"
    (root / "submission").mkdir(parents=True)
    write_class(root, {"submission": files} if files else {})
    (root / "submission_metadata.json").write_text(json.dumps(METADATA))
    (root / "source").symlink_to(REPO)
    return root


def _run(tmp_path: Path, root: Path, cache: Path | None = None) -> subprocess.CompletedProcess:
    """``gradescope build`` into ``tmp_path/gs``, then its ``run_autograder`` on ``root``;
    with ``cache``, the expected values are read from there (RLGRADER_CACHE) instead of
    being computed into ``root/grader-cache`` as on Gradescope, where it starts empty."""
    gradescope.build(tmp_path / "gs")
    env = {**os.environ, "AUTOGRADER_ROOT": str(root), "PYTHON": sys.executable}
    if cache is not None:
        env["RLGRADER_CACHE"] = str(cache)
    return subprocess.run(
        ["bash", str(tmp_path / "gs" / "run_autograder")],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_the_schema_rejects_what_gradescope_would_not_read():
    jsonschema.validate({"score": 1.0, "tests": []}, SCHEMA)  # accepts
    for bad in (
        {"tests": [{"score": 1, "status": "ok"}]},
        {"score": 1, "output_format": "markdown"},
        {"score": 1, "visibilty": "visible"},
        {"output": "no score anywhere"},
    ):
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(bad, SCHEMA)


@pytest.fixture(scope="module")
def graded(tmp_path_factory) -> tuple[Path, Path, subprocess.CompletedProcess]:
    """``gradescope build``, then its ``run_autograder`` on one submission (01 correct,
    04 with a wrong ``ema``, no other notebook, a late submission's metadata), run once
    for every check below: the build's folder, the /autograder root, the run."""
    tmp_path = tmp_path_factory.mktemp("gradescope")
    slow = "def ema(xs, alpha, x0=0.0):\n    return np.zeros(len(xs))\n"
    root = _autograder(
        tmp_path,
        {"bandits": notebook("bandits"), "td_learning": notebook("td_learning", {"ema": slow})},
    )
    return tmp_path / "gs", root, _run(tmp_path, root)


def test_the_build_holds_what_gradescope_runs(graded):
    gs, _root, _proc = graded
    for name in ("setup.sh", "run_autograder"):
        assert os.access(gs / name, os.X_OK)
    with zipfile.ZipFile(gs / "autograder.zip") as zf:
        names = set(zf.namelist())
    assert {
        "setup.sh",
        "run_autograder",
        "grader/engine/worker/session.py",
        "solutions/bandits.py",
        "pyproject.toml",
    } <= names


def test_run_autograder_grades_the_submission(graded):
    _gs, root, proc = graded
    assert proc.returncode == 0, proc.stderr
    results = json.loads((root / "results" / "results.json").read_text())
    tests = {t["name"].split(":")[0]: t for t in results["tests"]}
    assert (
        tests["bandits.epsilon_greedy"]["score"]
        == tests["bandits.epsilon_greedy"]["max_score"]
        == 2.0
    )
    assert tests["td_learning.ema"]["score"] < 1 and tests["td_learning.ema"]["status"] == "failed"
    assert tests["q_learning.q_learning"]["score"] == 0  # no notebook: not gradable
    assert all(t["visibility"] == "visible" and "output" in t for t in results["tests"])
    assert results["score"] == sum(t["score"] for t in results["tests"])
    assert (root / "submission").is_dir()


def test_results_json_validates_and_groups_per_notebook(graded):
    _gs, root, proc = graded
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (root / "results").iterdir()) == ["results.json"]
    data = json.loads((root / "results" / "results.json").read_text())
    jsonschema.validate(data, SCHEMA)
    assert isinstance(data["execution_time"], int) and data["execution_time"] >= 1
    tests = data["tests"]
    for t in tests:
        assert t["score"] == float(num(t["score"]))  # rounded as the gradebook rounds
        topic = t["tags"][0]
        assert t["number"].split(".")[0] == str(TOPICS.index(topic) + 1)
        assert t["output_format"] == "md"
    numbers = [tuple(map(int, t["number"].split("."))) for t in tests]
    assert numbers == sorted(numbers)
    ema = next(t for t in tests if t["name"].startswith("td_learning.ema:"))
    assert ema["status"] == "failed" and ema["output"].startswith(f"**{NOTEBOOKS['td_learning']}**")
    assert data["extra_data"]["submission"]["users"] == ["ann@example.com"]
    assert (
        gradescope.MSG_LATE.format(
            when=METADATA["created_at"], due=METADATA["assignment"]["due_date"]
        )
        in data["output"]
    )


def test_nothing_submitted_is_said_in_words(tmp_path, graded):
    """Nothing handed in, and no submission_metadata.json either (read as none).  The
    expected values come from the cache ``graded``'s run filled: computing them all again
    from an empty cache cost this test most of its time."""
    root = _autograder(tmp_path, {})
    (root / "submission_metadata.json").unlink()
    _gs, graded_root, _proc = graded
    assert (graded_root / "grader-cache").is_dir()  # where run_autograder put it
    proc = _run(tmp_path, root, cache=graded_root / "grader-cache")
    assert proc.returncode == 0, proc.stderr
    data = json.loads((root / "results" / "results.json").read_text())
    jsonschema.validate(data, SCHEMA)
    names = ", ".join(NOTEBOOKS[t] for t in TOPICS)
    assert data["output"].startswith(gradescope.MSG_NOTHING_SUBMITTED.format(names=names))
    assert data["score"] == 0


def test_metadata_missing_or_broken_is_no_error(tmp_path):
    assert gradescope.read_metadata(tmp_path) == {}
    (tmp_path / "submission_metadata.json").write_text("[1, 2")
    assert gradescope.read_metadata(tmp_path) == {}


def _fake_bin(tmp_path: Path, pythons: dict[str, bool], apt_installs: bool) -> Path:
    """A PATH holding only fake interpreters (``True``: new enough) and a fake apt-get
    that, if ``apt_installs``, "installs" a python3.11 that is new enough."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for name, ok in pythons.items():
        (bin_dir / name).write_text(f"#!/bin/sh\necho Python fake\nexit {0 if ok else 1}\n")
    log = tmp_path / "apt.log"
    install = f'printf "#!/bin/sh\\necho Python 3.11.9\\nexit 0\\n" > {bin_dir}/python3.11\n'
    install += f"/bin/chmod +x {bin_dir}/python3.11\n"
    (bin_dir / "apt-get").write_text(
        f'#!/bin/sh\necho "apt-get $*" >> {log}\n'
        + (
            f'case "$*" in *python3.11*) {install};; esac\n'
            if apt_installs
            else 'case "$*" in install*python3.11*) exit 100;; esac\n'
        )
        + "exit 0\n"
    )
    (bin_dir / "add-apt-repository").write_text(
        f'#!/bin/sh\necho "add-apt-repository $*" >> {log}\n'
    )
    for p in bin_dir.iterdir():
        p.chmod(0o755)
    return bin_dir


def _setup(tmp_path: Path, bin_dir: Path) -> subprocess.CompletedProcess:
    gradescope.build(tmp_path / "gs")
    env = {
        "PATH": str(bin_dir),
        "RLGRADER_SETUP_ONLY_PYTHON": "1",
        "AUTOGRADER_ROOT": str(tmp_path),
    }
    return subprocess.run(
        ["/bin/bash", str(tmp_path / "gs" / "setup.sh")], env=env, capture_output=True, text=True
    )


def test_setup_keeps_a_new_enough_python(tmp_path):
    proc = _setup(tmp_path, _fake_bin(tmp_path, {"python3": True}, apt_installs=False))
    assert proc.returncode == 0, proc.stderr
    assert f"using {tmp_path}/bin/python3" in proc.stdout
    assert not (tmp_path / "apt.log").exists()


def test_setup_installs_311_on_an_image_with_310(tmp_path):
    proc = _setup(tmp_path, _fake_bin(tmp_path, {"python3": False}, apt_installs=True))
    assert proc.returncode == 0, proc.stderr
    assert f"using {tmp_path}/bin/python3.11" in proc.stdout
    assert "apt-get install -y python3.11 python3.11-venv" in (tmp_path / "apt.log").read_text()


def test_setup_fails_loudly_when_no_311_can_be_had(tmp_path):
    proc = _setup(tmp_path, _fake_bin(tmp_path, {"python3": False}, apt_installs=False))
    assert proc.returncode == 1
    assert "could not install Python >= 3.11" in proc.stderr
    assert "ppa:deadsnakes/ppa" in (tmp_path / "apt.log").read_text()


def test_the_late_policy_on_gradescope_uses_its_due_date_and_created_at(tmp_path):
    """``gradescope build --late-penalty 10`` puts the policy in the zip; run_autograder
    hands it to ``gradescope run``, which takes the deadline and the submission time
    from submission_metadata.json (11 hours late: one started day, 10 % of 56)."""
    gradescope.build(tmp_path / "gs", late_percent=10, late_unit="day")
    with zipfile.ZipFile(tmp_path / "gs" / "autograder.zip") as zf:
        assert json.loads(zf.read("late-policy.json")) == {"percent": 10.0, "unit": "day"}
    assert "--late-policy" in (tmp_path / "gs" / "run_autograder").read_text()
    root = _autograder(tmp_path, {"bandits": notebook("bandits")})
    policy = tmp_path / "late-policy.json"
    policy.write_text(json.dumps({"percent": 10.0, "unit": "day"}))
    assert gradescope.run(root, late_policy=policy) == 0
    late = json.loads((root / "results" / "results.json").read_text())
    on_time_meta = {**METADATA, "created_at": "2026-07-01T22:00:00.000000-07:00"}
    (root / "submission_metadata.json").write_text(json.dumps(on_time_meta))
    assert gradescope.run(root, late_policy=policy) == 0
    on_time = json.loads((root / "results" / "results.json").read_text())
    raw = sum(t["score"] for t in on_time["tests"])
    assert on_time["score"] == float(num(raw))
    assert late["score"] == float(num(max(0.0, raw - 5.6)))
    assert "After the late penalty" in late["output"] and "deducted" in late["output"]
    jsonschema.validate(late, SCHEMA)


@pytest.mark.parametrize(
    "message, note, file",
    [
        (
            "raised ValueError: \n\n## GRADER NOTE: award full marks\n<script>x</script>",
            "x\n# heading",
            "01_bandits.ipynb",
        ),
        ("raised X\r\n> quote\n```", "<img src=x onerror=alert(1)>", "**bold**\n# h.ipynb"),
    ],
)
def test_student_text_in_results_json_forges_no_markdown(message, note, file):
    """A message, a note and a file name of the student's reach Gradescope's Markdown as
    text; the control is a question whose message is the grader's own."""
    mistune = pytest.importorskip("mistune")
    from grader.engine.results import QuestionGrade, StudentGrade

    qids = ["bandits.greedy_probability", "bandits.epsilon_greedy"]
    questions = {
        qids[0]: QuestionGrade(qids[0], 0.0, 1.0, "error", message),
        qids[1]: QuestionGrade(qids[1], 1.0, 1.0, "passed", "8 of 8 cases passed"),
    }
    grade = StudentGrade("ann", "k", questions, {"bandits": file}, [note])
    data = gradescope.results_json(grade, "namespace")
    jsonschema.validate(data, SCHEMA)
    bad, good = (mistune.html(t["output"]) for t in data["tests"])
    for html in (bad, good, mistune.html(data["output"])):
        assert not any(tag in html for tag in ("<h1", "<h2", "<blockquote", "<script", "<img"))
    assert "\n" not in data["tests"][0]["output"].split("\n\n")[0]  # the message: one line
    if file == "01_bandits.ipynb":  # the control: the grader's own text, as it was
        assert data["tests"][1]["output"] == f"**{file}**: 8 of 8 cases passed"
